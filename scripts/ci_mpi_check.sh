#!/usr/bin/env bash
# The `mpi` feature in CI (issue 17): install OpenMPI and libclang from Debian's packages when
# missing, build with the feature, run the MPI tests (1, 2 and 4 ranks give the same rows; a
# worker killed with SIGKILL, then --resume), and run the quick search under
# `mpirun --oversubscribe -n 3` against the serial build's run: the same evaluations.csv.
# Usage: scripts/ci_mpi_check.sh SERIAL_BINARY
set -euo pipefail
cd "$(dirname "$0")/.."
serial=$1
need=0
command -v mpirun > /dev/null || need=1
command -v mpicc > /dev/null || need=1
compgen -G "/usr/lib/llvm-*/lib/libclang*.so*" > /dev/null || need=1
if [ "$need" = 1 ]; then
    sudo=""
    [ "$(id -u)" = 0 ] || sudo=sudo
    $sudo apt-get update -q
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q libopenmpi-dev openmpi-bin libclang-dev
fi
# OpenMPI refuses to start as root unless told (CI containers run as root)
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
cargo build --release --locked --features mpi
cargo test --release --locked --features mpi --test mpi
out=target/mpi-check
rm -rf "$out"
"$serial" search designs/quick.toml --out "$out/serial" --quiet
mpirun --oversubscribe -n 3 target/release/sloshing-opt search designs/quick.toml \
    --out "$out/mpi3" --threads 1 --quiet
python3 scripts/compare_evaluations.py "$out/serial/evaluations.csv" "$out/mpi3/evaluations.csv"
