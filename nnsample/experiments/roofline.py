"""A roofline for the rollout kernel: its arithmetic per rollout-step, the CPU's peak, and the
share of that peak a measured rate reaches.

The operation counts are counted by hand from the kernel source (:mod:`nnsample.nn.kernels`), per
lane and rollout-step, stage by stage; a fused multiply-add counts 2, every other float operation
(add, multiply, min/max, abs, compare, select, round, division, square root) 1.  Divisions and
square roots are listed apart: they cost several times an FMA's throughput.  Bytes are those
read per rollout-step from memory other than registers: nothing for NN-[5,2,2] (its weights are
hoisted into locals once per lane group), the weights otherwise (from L1, where a lane group's
columns stay), and 16 bytes per obstacle point checked.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from nnsample.nn import network

#: float operations per lane and rollout-step of each stage on the obstacle-free path
#: (FMA = 2), counted from nnsample.nn.kernels
STAGES = {
    "model": 47,  # rate limit, tan_small, the bicycle step, the path length
    "sincos": 33,  # sincos_fast(phi): Cody-Waite reduction, two polynomials, quadrant selects
    "features": 22,  # the goal deviations in the vehicle frame, wrap_pi, normalisation
    "reach": 18,  # the tolerance test and the distance of the rank
    "virtual_velocity": 8,
    "bookkeeping": 13,  # status, value, step count, the group's live-lane test
    "tent": 45,  # the reachability bound (bounded batches)
}
TANH_OPS = 23  # clamp, x^2, 6 + 3 FMAs, x p, / q
CLIP_OPS = 3  # the output layer's clip and select (both forms are evaluated)
POINT_OPS = 62  # per obstacle point and lane: positions, box, filter, half-planes (swept: +24)
SWEPT_POINT_OPS = 24
DIVS = 2  # tan_small, dps (plus one per tanh unit)
SQRTS = 2  # path length, virtual velocity


def mlp_ops(layers: tuple[int, ...]) -> int:
    """Float operations of one forward pass: 2 i o per layer, tanh per unit, the output clip."""
    ops = 0
    for i, o in zip(layers[:-1], layers[1:], strict=True):
        ops += 2 * i * o + TANH_OPS * o
    return ops + CLIP_OPS * layers[-1]


def ops_per_step(layers: tuple[int, ...], points: float = 0.0, swept: bool = True) -> dict:
    """Float operations, divisions, square roots and bytes per lane and rollout-step for a
    network, with ``points`` obstacle points checked per step (on average)."""
    layers = tuple(layers)
    units = sum(layers[1:])
    p = network.n_params(layers)
    per_point = POINT_OPS + (SWEPT_POINT_OPS if swept else 0)
    flops = mlp_ops(layers) + sum(STAGES.values()) + per_point * points
    return dict(flops=flops, divisions=DIVS + units, sqrts=SQRTS,
                bytes=(0 if p <= 32 else 4 * p) + 16 * points)


@dataclass(frozen=True)
class Peak:
    """The CPU's float32 peak by vector width x FMA units x 2 x clock x cores."""

    cores: int
    clock_ghz: float
    vector_lanes: int
    fma_units: int

    @property
    def gflops(self) -> float:
        return self.cores * self.clock_ghz * self.vector_lanes * self.fma_units * 2

    def describe(self) -> str:
        return (f"{self.cores} cores x {self.clock_ghz:.2f} GHz x {self.vector_lanes} float32 "
                f"lanes x {self.fma_units} FMA units x 2 = {self.gflops:.0f} GFLOP/s")


def cpu_peak(cores: int | None = None, fma_units: int = 2) -> Peak:
    """This machine's peak: its cores, ``cpu MHz`` and widest vector unit from /proc/cpuinfo
    (AVX-512: 16 float32 lanes, AVX2: 8, else 4).  ``fma_units``: 2 is an assumption (one
    cannot read it from the flags); an AMD Zen 4 executes a 512-bit FMA as two 256-bit halves,
    which halves the peak this formula gives."""
    text = ""
    try:
        with open("/proc/cpuinfo") as f:
            text = f.read()
    except OSError:
        pass
    mhz = re.search(r"cpu MHz\s*:\s*([\d.]+)", text)
    flags = re.search(r"^flags\s*:(.*)$", text, re.M)
    fl = set(flags.group(1).split()) if flags else set()
    lanes = 16 if "avx512f" in fl else 8 if "avx2" in fl else 4
    return Peak(cores or os.cpu_count() or 1, float(mhz.group(1)) / 1000 if mhz else float("nan"),
                lanes, fma_units)


def share_of_peak(rollout_steps_per_s: float, layers: tuple[int, ...], peak: Peak,
                  points: float = 0.0, swept: bool = True) -> float:
    """The share of ``peak`` a rate of rollout-steps reaches, at :func:`ops_per_step`'s count."""
    return rollout_steps_per_s * ops_per_step(layers, points, swept)["flops"] / (peak.gflops * 1e9)
