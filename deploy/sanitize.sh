#!/usr/bin/env bash
# The tests under the sanitizers (deploy/test.sh runs it after the Release suite):
#   asan  AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/): the readers' fuzzing, the
#         mesh and kernel code, the solver, the scheduler, the in-process hub and the DDS
#         transport, service and multi-process tests, whose coordinator and worker processes
#         are the instrumented binary too;
#   tsan  ThreadSanitizer (build-tsan/): the in-process hub and the DDS tests, where OpenMP,
#         Fast DDS's listener threads and the hub meet.
# Each build compiles only the test files it runs (an instrumented build of everything does not
# fit the test budget on two cores); docs/report.md ("Build guards") says what it covers.
# Usage: sanitize.sh [asan|tsan|all]   (default all)
set -euo pipefail
cd "$(dirname "$0")/.."
which=${1:-all}
src=$(pwd)
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)

configure() {  # DIR SANITIZERS CONCEPTS
  # Configured on every run, so that a changed list of concepts takes effect. -O1: instrumented
  # Eigen at -O0 is too slow to run the tests. Warnings are the Release build's business (GCC's
  # -Wmaybe-uninitialized misfires inside instrumented libstdc++).
  local gen=("${generator[@]}")
  [[ -f $1/CMakeCache.txt ]] && gen=()  # the generator of an existing tree cannot change
  cmake -S . -B "$1" "${gen[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 \
    -DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -DSPRAYPLAN_SANITIZE="$2" -DSPRAYPLAN_WERROR=OFF \
    -DSPRAYPLAN_BUILD_BENCH=OFF "-DSPRAYPLAN_TEST_CONCEPTS=$3" >/dev/null
}

# In-process tests run directly; the DDS ones inside a loopback-only network namespace, as in
# the Release suite (tests/CMakeLists.txt).
dds_groups='DdsTransport.*:MultiProcess.*:Service.*'

if [[ $which == asan || $which == all ]]; then
  configure build-asan address,undefined \
    'fuzz_readers;mesh_io;objective;solver;scheduler;decomposition;distribution;journal;visibility;dds_transport;multiprocess;service'
  cmake --build build-asan --parallel "$(nproc)" --target sprayplan_tests
  # new_delete_type_mismatch=0: Fast DDS 2.9 deletes its StatisticsReaderImpl through a base of
  # another size (DataReaderImpl's destructor), in every participant's teardown.
  export ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:strict_string_checks=1:max_allocation_size_mb=1024:new_delete_type_mismatch=0
  export LSAN_OPTIONS=suppressions=$src/tests/sanitizers/lsan.supp:print_suppressions=0
  export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:suppressions=$src/tests/sanitizers/ubsan.supp
  build-asan/tests/sprayplan_tests --gtest_brief=1 "--gtest_filter=-$dds_groups:DdsHelper.*"
  # Memory errors only in the processes: the report's pictures load Mesa's driver, whose leak
  # of 112 bytes LeakSanitizer cannot name once libEGL has unloaded it (no module to suppress).
  ASAN_OPTIONS=$ASAN_OPTIONS:detect_leaks=0 \
    tests/run_in_netns.sh build-asan/tests/sprayplan_tests --gtest_brief=1 "--gtest_filter=$dds_groups"
  unset ASAN_OPTIONS LSAN_OPTIONS UBSAN_OPTIONS
  echo "sanitize: AddressSanitizer + UndefinedBehaviorSanitizer: no finding"
fi

if [[ $which == tsan || $which == all ]]; then
  configure build-tsan thread 'distribution;dds_transport;multiprocess;service'
  cmake --build build-tsan --parallel "$(nproc)" --target sprayplan_tests
  # libgomp is not instrumented: TSan cannot see its barriers and would report every parallel
  # loop. One OpenMP thread keeps the listener threads, the hub's workers and the main thread.
  export OMP_NUM_THREADS=1
  export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$src/tests/sanitizers/tsan.supp"
  build-tsan/tests/sprayplan_tests --gtest_brief=1 "--gtest_filter=Distribution.*"
  tests/run_in_netns.sh build-tsan/tests/sprayplan_tests --gtest_brief=1 "--gtest_filter=$dds_groups"
  unset OMP_NUM_THREADS TSAN_OPTIONS
  echo "sanitize: ThreadSanitizer: no finding"
fi
