#!/usr/bin/env bash
# CUDA check for nnsample on a bare Linux machine with an NVIDIA GPU and Python 3.10-3.12.
# Usage: scripts/gpu_check.sh OUT_DIR     (must finish in under 8 minutes)
#  1. installs the package into a fresh venv;
#  2. runs the CUDA tests against the CPU (same candidates from the counter-based RNG, rollouts
#     and closed-loop trajectories within float tolerance, first differing step reported);
#  3. benchmarks: bench kernel (0 and 20 points) and bench closed-loop for exp2-nn522 and
#     exp3-explicit on CUDA, CSV files into OUT_DIR.
set -euo pipefail
OUT="${1:?usage: scripts/gpu_check.sh OUT_DIR}"
mkdir -p "$OUT"
cd "$(dirname "$0")/.."
export TI_SKIP_VERSION_CHECK=ON ENABLE_TAICHI_HEADER_PRINT=False
PY=${PYTHON:-python3}
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv > "$OUT/gpu.csv" || true
test -x .venv-gpu/bin/python || "$PY" -m venv .venv-gpu
.venv-gpu/bin/python -m pip install --quiet --upgrade pip
.venv-gpu/bin/python -m pip install --quiet -e ".[dev]"
start=$(date +%s)
.venv-gpu/bin/python -m pytest -q tests/test_cuda.py 2>&1 | tee "$OUT/test_cuda.txt"
.venv-gpu/bin/python -m nnsample bench kernel --arch cuda --obstacles 0 --out "$OUT/kernel.csv"
.venv-gpu/bin/python -m nnsample bench kernel --arch cuda --obstacles 20 --out "$OUT/kernel.csv"
.venv-gpu/bin/python -m nnsample bench closed-loop --arch cuda --experiment exp2-nn522 --seeds 1 \
    --out "$OUT/closed_loop.csv"
.venv-gpu/bin/python -m nnsample bench closed-loop --arch cuda --experiment exp3-explicit --seeds 1 \
    --out "$OUT/closed_loop.csv"
echo "gpu_check done in $(( $(date +%s) - start )) s" | tee "$OUT/done.txt"
