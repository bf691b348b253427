#!/usr/bin/env bash
# tether tests: builds the tree (installing missing packages first) and runs the whole CTest suite.
#
#   tools/test.sh             Release build in build/
#   tools/test.sh --sanitize  AddressSanitizer + UndefinedBehaviorSanitizer build in build-asan/
# TETHER_WERROR=ON makes warnings errors (CI).
set -euo pipefail

cd "$(dirname "$0")/.."
tools/setup.sh --deps

dir=build
options=(-DCMAKE_BUILD_TYPE=Release "-DTETHER_WERROR=${TETHER_WERROR:-OFF}")
if [ "${1:-}" = "--sanitize" ]; then
  dir=build-asan
  # -O1 with line tables only: what the sanitizers' own docs recommend, and 40 % less compile time
  # than -O2 -g (pipeline.cpp: 65 against 111 s), which is most of this pass.
  options=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" -DTETHER_SANITIZE=ON
    -DTETHER_BUILD_BENCHMARKS=OFF "-DTETHER_WERROR=${TETHER_WERROR:-OFF}")
  export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:${ASAN_OPTIONS:-}"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
fi

cmake -S . -B "$dir" "${options[@]}"
cmake --build "$dir" -j2
if [ "${1:-}" = "--sanitize" ]; then
  # Whole-scenario runs (label integration) take minutes under the sanitizers, and so do these
  # whole-pipeline tests (2.5 to 6.5 min each, 40 % of the pass's test time). Shorter runs of the
  # same paths stay in (the global start without a pose and in odometry mode, a requested
  # re-localization, the lost transition, bbs2d's accuracy), and the Release pass runs them all.
  long_pipelines='Relocalization\.AKidnappedStartIsFoundAgainAndTracked'
  long_pipelines+='|GlobalInitialization\.(RefusesAMapOfAnotherPlace|IndoorStartWithBbs4dVerifiesOnTheSurfaceTest)'
  long_pipelines+='|GlobalAccuracy\.TopHypothesisWithinHalfMetreAndTwoDegrees/bbs4d_indoor'
  ctest --test-dir "$dir" --output-on-failure -j2 -LE integration -E "$long_pipelines"
else
  ctest --test-dir "$dir" --output-on-failure -j2
fi
