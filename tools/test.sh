#!/usr/bin/env bash
# tether tests: builds the tree (installing missing packages first) and runs the whole CTest suite.
#
#   tools/test.sh             Release build in build/
#   tools/test.sh --sanitize  AddressSanitizer + UndefinedBehaviorSanitizer build in build-asan/: the
#                             unit tests and a chosen set of integration tests
# Labels (tests/CMakeLists.txt): `ctest --test-dir build -L unit` is the fast suite.
# TETHER_WERROR=ON makes warnings errors (CI).
set -euo pipefail

cd "$(dirname "$0")/.."
tools/setup.sh --deps

# ccache (CMakeLists.txt: TETHER_CCACHE): paths relative to the clone, and the working folder out
# of the hash, so that a clone anywhere hits what an earlier one compiled.
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=true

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
  export LSAN_OPTIONS="suppressions=$PWD/tools/sanitizers/lsan.supp:print_suppressions=0:${LSAN_OPTIONS:-}"
fi

cmake -S . -B "$dir" "${options[@]}"
cmake --build "$dir" -j2
if [ "${1:-}" = "--sanitize" ]; then
  # Every unit test, and the integration tests that reach code no unit test does in a short run:
  # the CLI, the global start without a pose, re-localization's configuration and its default,
  # the session API and its reset on stamps that jump back, the position-prior plugin, the global
  # localizers' bad input, search hint and bbs2d's accuracy (on two places). Whole scenarios and the long pipelines (minutes each under
  # the sanitizers) are the Release pass's.
  ctest --test-dir "$dir" --output-on-failure -j2 -L unit
  chosen='^(Cli\.|MapFootprint\.|PositionPrior\.|GlobalHint\.'
  chosen+='|GlobalInitialization\.StartsTrackingWithNoInitialPose'
  chosen+='|Relocalization\.(OnByDefaultAndIgnoredInOdometryMode|ConfigurationErrorsNameTheKey)'
  chosen+='|LocalizationSession\.(APushedStreamGivesTheRunsTrajectory|ARelocalizationRequestWithoutALocalizerIsAnError)'
  chosen+='|LiveSession\.TheStreamReplayedFromItsStartResetsOnceAndTracksAgain'
  chosen+='|GlobalBadInput\.(EmptyMapIsAnError|MapWithNothingInTheSliceIsAClearError|EmptyScanIsAnError|ScanOfTheFloorAloneGivesNoHypothesis)'
  chosen+='|Sim/GlobalAccuracy\..*/bbs2d_)'
  ctest --test-dir "$dir" --output-on-failure -j2 -L integration -R "$chosen"
else
  ctest --test-dir "$dir" --output-on-failure -j2
fi
