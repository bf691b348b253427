#!/usr/bin/env bash
# tether tests: builds the tree (installing missing packages first) and runs the whole CTest suite.
#
#   tools/test.sh             Release build in build/
#   tools/test.sh --sanitize  AddressSanitizer + UndefinedBehaviorSanitizer build in build-asan/: the
#                             unit tests and a chosen set of integration tests
#   tools/test.sh --tsan      ThreadSanitizer build in build-tsan/ (clang-14, libomp with Archer for
#                             the OpenMP regions): the tests of the multi-threaded code only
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

if [ "${1:-}" = "--tsan" ]; then
  # ThreadSanitizer sees a race only in instrumented code, and GCC's libgomp synchronises its
  # threads where it cannot see: this pass is built with clang and LLVM's libomp, whose Archer
  # tool (OMP_TOOL_LIBRARIES) tells ThreadSanitizer the OpenMP barriers, so the regions are
  # checked with their threads. tools/sanitizers/tsan.supp: third-party code only.
  dir=build-tsan
  options=(-DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" -DTETHER_TSAN=ON -DTETHER_BUILD_BENCHMARKS=OFF
    "-DTETHER_WERROR=${TETHER_WERROR:-OFF}")
  export TSAN_OPTIONS="suppressions=$PWD/tools/sanitizers/tsan.supp:halt_on_error=1:second_deadlock_stack=1:${TSAN_OPTIONS:-}"
  export OMP_TOOL_LIBRARIES=/usr/lib/llvm-14/lib/libarcher.so
  # OpenMP regions with more threads than this machine's two cores: more interleavings.
  export OMP_NUM_THREADS="${OMP_NUM_THREADS:-4}"
  cmake -S . -B "$dir" "${options[@]}"
  # The threaded code and its tests only (a whole ThreadSanitizer tree is an hour on two cores):
  # the WebSocket server's poll thread and queues (sink/foxglove); the OpenMP regions of the
  # k-d tree and covariances, of the vgicp and ndt backends (the conformance suite's quick
  # variant), of deskew and of the global localizers' search; the session, live.
  targets=(foxglove_test tether_sink_foxglove registration_internals_test registration_conformance_test
    tether_registration_vgicp tether_registration_ndt tether_source_sim tether_source_dataset tether_sink_trajectory
    tether_sink_jsonl tether_preprocess_voxel_grid tether_preprocess_crop tether_preprocess_deskew tether_global_bbs2d
    tether_global_bbs4d tether_cli global_bad_input_test deskew_test session_live_faults_test session_live_test)
  cmake --build "$dir" -j2 --target "${targets[@]}"
  chosen='^(WebSocket\.|Foxglove|KdTree\.|Covariance\.|SurfaceLayers\.|Deskew\.|LiveFaults\.'
  chosen+='|InTree/RegistrationConformance\.(SmallGicpPairFromIdentity|Kitti1To0FromIdentity|ThreadCountDoesNotChangeTheResult|SavedTargetsLoadIdentically)/'
  chosen+='|GlobalBadInput\.(EmptyMapIsAnError|MapWithNothingInTheSliceIsAClearError|EmptyScanIsAnError|ScanOfTheFloorAloneGivesNoHypothesis)'
  chosen+='|LiveSession\.ScansStoppingFor2sRaiseNoScansAtTheTimeoutAndTrackingComesBack)'
  ctest --test-dir "$dir" --output-on-failure -j2 -R "$chosen"
  exit 0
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
