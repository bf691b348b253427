#!/usr/bin/env bash
# Installs the build tree into a temporary prefix, checks that the installed `tether` finds the
# installed modules and config, and builds and loads an out-of-tree module and the two templates
# with find_package(tether), against the SDK alone (tether::sdk, tether::factor_sdk).
set -euo pipefail
build_dir="$1"
source_dir="$2"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

cmake --install "$build_dir" --prefix "$work/prefix" > "$work/install.log"
tether="$work/prefix/bin/tether"
test -x "$tether"

# The installed binary finds the installed modules (not the build tree's).
"$tether" modules --json > "$work/modules.json"
for m in source/dataset preprocess/crop preprocess/voxel_grid sink/trajectory; do
  kind="${m%/*}"; name="${m#*/}"
  grep -q "\"path\": \"$work/prefix/lib[^\"]*/tether/modules/libtether_${kind}_${name}.so\"" "$work/modules.json" ||
    { echo "installed tether does not list $m from the prefix"; cat "$work/modules.json"; exit 1; }
done
test -f "$work/prefix/share/tether/config/demo.yaml"
test -f "$work/prefix/include/tether/registration.hpp"
# The ROS 1 daemon's systemd unit names the prefix's binary and environment file, which is there.
unit="$work/prefix/lib/systemd/system/tether-ros1.service"
grep -q "^ExecStart=$work/prefix/bin/tether run \${TETHER_PIPELINE} --out \${TETHER_OUT}" "$unit" || { cat "$unit"; exit 1; }
grep -q "^EnvironmentFile=$work/prefix/etc/tether/tether-ros1.env$" "$unit" || { cat "$unit"; exit 1; }
grep -q "^ROS_MASTER_URI=" "$work/prefix/etc/tether/tether-ros1.env"
if command -v systemd-analyze > /dev/null; then systemd-analyze verify "$unit"; fi

# An out-of-tree module against the installed SDK, found through TETHER_MODULE_PATH.
cmake -S "$source_dir/tests/install/external_module" -B "$work/ext" -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_BUILD_TYPE=Release > "$work/ext.log"
cmake --build "$work/ext" -j2 > "$work/ext_build.log"
TETHER_MODULE_PATH="$work/ext" "$tether" modules --kind preprocess > "$work/ext_modules.txt"
grep -q "preprocess/mirror 0.0.1" "$work/ext_modules.txt" || { cat "$work/ext_modules.txt"; exit 1; }
# The templates users copy (modules/template, plugins/template) build the same way and load.
for template in modules/template plugins/template; do
  dir="$work/$(echo "$template" | tr / _)"
  cmake -S "$source_dir/$template" -B "$dir" -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release \
    > "$dir.log" 2>&1 || { cat "$dir.log"; exit 1; }
  cmake --build "$dir" -j2 > "$dir.build.log" 2>&1 || { cat "$dir.build.log"; exit 1; }
done
# Out of tree as in tree, a module links the SDK (tether::sdk, a factor plugin tether::factor_sdk)
# and never the engine.
for lib in "$work/ext/libtether_preprocess_mirror.so" "$work/modules_template/libtether_preprocess_intensity_filter.so" \
  "$work/plugins_template/libtether_factor_heading_prior.so"; do
  needed="$(readelf -d "$lib" | grep NEEDED)"
  grep -q 'libtether_sdk\.so' <<< "$needed" || { echo "$lib does not link libtether_sdk:"; echo "$needed"; exit 1; }
  if grep -q 'libtether_core' <<< "$needed"; then echo "$lib links libtether_core (the engine):"; echo "$needed"; exit 1; fi
done
test -f "$work/prefix/include/tether/factor/se3_manifold.hpp"
# Ceres is public in tether::factor_sdk, not in tether::sdk.
targets="$(cat "$work/prefix/lib"*/cmake/tether/tetherTargets.cmake)"
links_of() { sed -n "/^set_target_properties($1 PROPERTIES/,/^)/p" <<< "$targets" | grep INTERFACE_LINK_LIBRARIES || true; }
links_of tether::factor_sdk | grep -q 'Ceres' || { echo "the installed tether::factor_sdk does not pass Ceres on"; exit 1; }
if links_of tether::sdk | grep -q 'Ceres'; then echo "the installed tether::sdk passes Ceres on"; exit 1; fi
TETHER_MODULE_PATH="$work/modules_template:$work/plugins_template" "$tether" modules > "$work/templates.txt"
grep -q "preprocess/intensity_filter 0.1.0" "$work/templates.txt" || { cat "$work/templates.txt"; exit 1; }
grep -q "factor/heading_prior 0.1.0" "$work/templates.txt" || { cat "$work/templates.txt"; exit 1; }
# The template plugin's own tests, on the installed tether::testing (and GoogleTest).
test -x "$work/plugins_template/heading_prior_test" ||
  { echo "plugins/template: heading_prior_test was not built (tether::testing or GTest not found)"; cat "$work/plugins_template.log"; exit 1; }
ctest --test-dir "$work/plugins_template" --output-on-failure > "$work/template_tests.log" 2>&1 ||
  { cat "$work/template_tests.log"; exit 1; }
# The installed registration conformance suite, built out of tree and run on the installed ndt
# (the small real pair and the synthetic tests; the KITTI pairs need the shared data).
cmake -S "$source_dir/tests/install/external_backend_test" -B "$work/backend_test" -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_BUILD_TYPE=Release > "$work/backend_test.log" 2>&1 || { cat "$work/backend_test.log"; exit 1; }
cmake --build "$work/backend_test" -j2 > "$work/backend_test_build.log" 2>&1 || { cat "$work/backend_test_build.log"; exit 1; }
"$work/backend_test/conformance_test" --gtest_brief=1 \
  --gtest_filter='*SmallGicpPair*:*Gradient*:*Hessian*:*Rejects*:*SavedTargets*:*ThinWalls*' > "$work/backend_test_run.log" 2>&1 ||
  { cat "$work/backend_test_run.log"; exit 1; }
grep -q "PASSED.* [1-9][0-9]* tests" "$work/backend_test_run.log" || { cat "$work/backend_test_run.log"; exit 1; }
echo "install test: ok"
