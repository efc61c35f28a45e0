#!/usr/bin/env bash
# Sets up what fluidbed needs (Debian packages), builds, and runs the whole test suite (GoogleTest via CTest;
# MPI tests under mpiexec with 2-4 ranks, oversubscribed where needed). Exit status is CTest's.
#   usage: tools/run-tests.sh [extra ctest arguments, e.g. -L dem or -R restart]
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
BUILD_DIR=${BUILD_DIR:-build}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
start=$(date +%s)
status=0
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)" --timeout 1200 "$@" || status=$?
echo "fluidbed tests: $(( $(date +%s) - start )) s, ctest exit status $status"
exit $status
