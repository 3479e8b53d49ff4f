"""Call-free float32 math for the Taichi kernels (work on scalars and on lane vectors alike).

Taichi lowers ``ti.sin``/``ti.tanh`` on the CPU to libm calls, which cannot be vectorised across
lanes and dominate a naive kernel.  These polynomial/rational forms are accurate to a few float32
ulps on the ranges used and contain only arithmetic, selects and one division:

* ``tanh_fast``: the 13/6 rational minimax approximation on [-7.905, 7.905] (as used by Eigen),
  clamped outside (tanh is +-1 to float32 precision there);
* ``sincos_fast``: Cody-Waite reduction by pi/2 and the cephes minimax polynomials on
  [-pi/4, pi/4], quadrant by select;
* ``tan_small``: sin/cos polynomials without reduction, valid for |x| <= pi/4 (the steering angle
  is at most 40 deg = 0.698 rad);
* ``sincos_pi``: branch-free sin and cos on [-pi, pi] (least-squares polynomials of degree 13
  and 14 fitted on Chebyshev nodes; at most 6e-7 from sin/cos in float32), for the random angles
  of Box-Muller, where the quadrant selects of ``sincos_fast`` mispredict;
* ``log_fast`` and ``exp_fast``: cephes ``logf`` and ``expf``.

``sincos_pi``, ``log_fast`` and ``exp_fast`` are the one-lane case of ``sincos_pi_lanes``,
``log_lanes`` and ``exp_lanes``, which the candidate draws call on a lane vector with vectoriser
seeds between the polynomial's steps (:data:`SEED_EVERY`): the same operations, so the same bits.

The kernels use nothing else (no libm call): with Taichi's IEEE float32 arithmetic
(``fast_math`` off, :func:`nnsample.nn.runtime.init`) every result is then fixed by the
operations as written: the same on every x86-64 CPU (CUDA, which also rounds basic
operations by IEEE when fast math is off, is not yet tested against it).
"""


import math

import numpy as np
import taichi as ti

#: Horner steps between two vectoriser seeds in the ``*_lanes`` forms.  LLVM's SLP vectoriser,
#: which turns the lanes' scalar operations into vector ones, starts from a seed (a reduction or
#: stores to consecutive addresses) and follows operands at most 12 operations deep; a longer
#: chain (a polynomial after a hash) is vectorised only in parts, the rest runs lane by lane.  A
#: seed is an integer reduction of one lane vector that guards a harmless store (the caller's
#: ``seed`` hook); every lane's operations stay the same, so do their bits.
SEED_EVERY = 4
TANH_CLAMP = 7.90531110763549805
_A = (
    4.89352455891786e-03,
    6.37261928875436e-04,
    1.48572235717979e-05,
    5.12229709037114e-08,
    -8.60467152213735e-11,
    2.00018790482477e-13,
    -2.76076847742355e-16,
)
_B = (4.89352518554385e-03, 2.26843463243900e-03, 1.18534705686654e-04, 1.19825839466702e-06)
_S = (-1.6666654611e-1, 8.3321608736e-3, -1.9515295891e-4)
_C = (4.166664568298827e-2, -1.388731625493765e-3, 2.443315711809948e-5)
PIO2_HI = 1.5703125
PIO2_LO = 4.837512969970703125e-4
PIO2_LO2 = 7.54978995489188216e-8
TWO_OVER_PI = 2.0 / math.pi


@ti.func
def tanh_fast(x):
    x = ti.min(ti.max(x, -TANH_CLAMP), TANH_CLAMP)
    x2 = x * x
    p = _A[6]
    p = p * x2 + _A[5]
    p = p * x2 + _A[4]
    p = p * x2 + _A[3]
    p = p * x2 + _A[2]
    p = p * x2 + _A[1]
    p = p * x2 + _A[0]
    q = _B[3]
    q = q * x2 + _B[2]
    q = q * x2 + _B[1]
    q = q * x2 + _B[0]
    return x * p / q


@ti.func
def _sin_poly(r, r2):
    return r + r * r2 * (_S[0] + r2 * (_S[1] + r2 * _S[2]))


@ti.func
def _cos_poly(r2):
    return 1.0 - 0.5 * r2 + r2 * r2 * (_C[0] + r2 * (_C[1] + r2 * _C[2]))


@ti.func
def sincos_fast(x):
    k = ti.round(x * TWO_OVER_PI)
    r = ((x - k * PIO2_HI) - k * PIO2_LO) - k * PIO2_LO2
    r2 = r * r
    sr = _sin_poly(r, r2)
    cr = _cos_poly(r2)
    q = ti.cast(k, ti.i32) & 3
    s = ti.select(q == 0, sr, ti.select(q == 1, cr, ti.select(q == 2, -sr, -cr)))
    c = ti.select(q == 0, cr, ti.select(q == 1, -sr, ti.select(q == 2, -cr, sr)))
    return s, c


@ti.func
def tan_small(x):
    x2 = x * x
    return _sin_poly(x, x2) / _cos_poly(x2)


_SPI = (9.99999994e-01, -1.66666646e-01, 8.33331028e-03, -1.98401517e-04, 2.75293925e-06,
        -2.46764684e-08, 1.34499106e-10)
_CPI = (1.00000000e+00, -4.99999998e-01, 4.16666635e-02, -1.38888630e-03, 2.48005529e-05,
        -2.75347996e-07, 2.06035911e-09, -9.72255609e-12)


@ti.func
def no_seed(sink: ti.template(), v):
    """The seed hook of the scalar forms: nothing."""
    pass


@ti.func
def sincos_pi_lanes(x, seed: ti.template(), sink: ti.template()):
    """(sin x, cos x) of each lane of ``x`` (a ``ti.Vector``), |x| <= pi, branch-free;
    ``seed(sink, v)`` is called every :data:`SEED_EVERY` steps of each polynomial (a vectoriser
    seed, see :data:`SEED_EVERY`; it changes no operation)."""
    x2 = x * x
    ps = ti.Vector([_SPI[6] for _ in ti.static(range(x.n))])
    pc = ti.Vector([_CPI[7] for _ in ti.static(range(x.n))])
    for i in ti.static(range(5, -1, -1)):
        for l in ti.static(range(x.n)):
            ps[l] = ps[l] * x2[l] + _SPI[i]
        if ti.static(i % SEED_EVERY == 0):
            seed(sink, ps)
    for i in ti.static(range(6, -1, -1)):
        for l in ti.static(range(x.n)):
            pc[l] = pc[l] * x2[l] + _CPI[i]
        if ti.static(i % SEED_EVERY == 0):
            seed(sink, pc)
    return ps * x, pc


@ti.func
def sincos_pi(x):
    """(sin x, cos x) for |x| <= pi, branch-free (:func:`sincos_pi_lanes` of one lane)."""
    s, c = sincos_pi_lanes(ti.Vector([x]), no_seed, 0)
    return s[0], c[0]


_LOG = (7.0376836292e-2, -1.1514610310e-1, 1.1676998740e-1, -1.2420140846e-1, 1.4249322787e-1,
        -1.6668057665e-1, 2.0000714765e-1, -2.4999993993e-1, 3.3333331174e-1)
SQRTHF = 0.707106781186547524
LN2 = 0.693147180559945309


@ti.func
def log_lanes(x, seed: ti.template(), sink: ti.template()):
    """Natural log of each lane of ``x`` (a ``ti.Vector`` of positive normal float32; cephes
    logf, call-free); ``seed(sink, v)`` every :data:`SEED_EVERY` steps of the polynomial."""
    f = ti.Vector([0.0 for _ in ti.static(range(x.n))])
    ef = ti.Vector([0.0 for _ in ti.static(range(x.n))])
    for l in ti.static(range(x.n)):
        bits = ti.bit_cast(x[l], ti.i32)
        e = ((bits >> 23) & 0xFF) - 126
        m = ti.bit_cast((bits & 0x007FFFFF) | 0x3F000000, ti.f32)  # [0.5, 1)
        small = m < SQRTHF
        e = ti.select(small, e - 1, e)
        f[l] = ti.select(small, m + m - 1.0, m - 1.0)
        ef[l] = ti.cast(e, ti.f32)
    z = f * f
    y = ti.Vector([_LOG[0] for _ in ti.static(range(x.n))])
    for i in ti.static(range(1, 9)):
        for l in ti.static(range(x.n)):
            y[l] = y[l] * f[l] + _LOG[i]
        if ti.static(i % SEED_EVERY == 0):
            seed(sink, y)
    y = y * f * z - 0.5 * z
    return f + y + ef * LN2


@ti.func
def log_fast(x):
    """Natural log of a positive normal float32 (:func:`log_lanes` of one lane)."""
    return log_lanes(ti.Vector([x]), no_seed, 0)[0]


_EXP = (1.9875691500e-4, 1.3981999507e-3, 8.3334519073e-3, 4.1665795894e-2, 1.6666665459e-1,
        5.0000001201e-1)
EXP_C1 = 0.693359375
EXP_C2 = -2.12194440e-4
LOG2E = 1.44269504088896341
EXP_LO = -87.0  # exp_fast is for arguments in [EXP_LO, EXP_HI] (clamped; normal results)
EXP_HI = 88.0


@ti.func
def exp_lanes(x, seed: ti.template(), sink: ti.template()):
    """e**x of each lane of ``x`` (a ``ti.Vector``) in [EXP_LO, EXP_HI] (clamped outside;
    cephes expf, call-free); ``seed(sink, v)`` every :data:`SEED_EVERY` steps of the polynomial."""
    xc = ti.min(ti.max(x, EXP_LO), EXP_HI)
    k = ti.round(xc * LOG2E)
    r = (xc - k * EXP_C1) - k * EXP_C2
    p = ti.Vector([_EXP[0] for _ in ti.static(range(x.n))])
    for i in ti.static(range(1, 6)):
        for l in ti.static(range(x.n)):
            p[l] = p[l] * r[l] + _EXP[i]
        if ti.static(i % SEED_EVERY == 0):
            seed(sink, p)
    y = (p * (r * r) + r) + 1.0
    out = ti.Vector([0.0 for _ in ti.static(range(x.n))])
    for l in ti.static(range(x.n)):
        out[l] = y[l] * ti.bit_cast((ti.cast(k[l], ti.i32) + 127) << 23, ti.f32)
    return out


@ti.func
def exp_fast(x):
    """e**x for x in [EXP_LO, EXP_HI] (:func:`exp_lanes` of one lane)."""
    return exp_lanes(ti.Vector([x]), no_seed, 0)[0]


@ti.func
def wrap_pi(d):
    """Wrap to (-pi, pi]."""
    return d - (2.0 * math.pi) * ti.ceil((d - math.pi) * (0.5 / math.pi))


# NumPy mirrors (float64), used by the tests to bound the approximation error.
def tanh_fast_np(x: np.ndarray) -> np.ndarray:
    x = np.clip(np.asarray(x, dtype=np.float64), -TANH_CLAMP, TANH_CLAMP)
    x2 = x * x
    p = np.polyval(_A[::-1], x2)
    q = np.polyval(_B[::-1], x2)
    return x * p / q


def log_fast_np(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.float32)
    m, e = np.frexp(x.astype(np.float64))
    small = m < SQRTHF
    e = np.where(small, e - 1, e)
    f = np.where(small, 2 * m - 1, m - 1)
    z = f * f
    y = np.polyval(_LOG, f)
    y = y * f * z - 0.5 * z
    return f + y + e * LN2


def exp_fast_np(x: np.ndarray) -> np.ndarray:
    x = np.clip(np.asarray(x, dtype=np.float64), EXP_LO, EXP_HI)
    k = np.round(x * LOG2E)
    r = (x - k * EXP_C1) - k * EXP_C2
    return (np.polyval(_EXP, r) * r * r + r + 1.0) * np.exp2(k)


def sincos_pi_np(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=np.float64)
    x2 = x * x
    return x * np.polyval(_SPI[::-1], x2), np.polyval(_CPI[::-1], x2)


def sincos_fast_np(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=np.float64)
    k = np.round(x * TWO_OVER_PI)
    r = ((x - k * PIO2_HI) - k * PIO2_LO) - k * PIO2_LO2
    r2 = r * r
    sr = r + r * r2 * (_S[0] + r2 * (_S[1] + r2 * _S[2]))
    cr = 1.0 - 0.5 * r2 + r2 * r2 * (_C[0] + r2 * (_C[1] + r2 * _C[2]))
    q = k.astype(np.int64) & 3
    s = np.choose(q, [sr, cr, -sr, -cr])
    c = np.choose(q, [cr, -sr, -cr, sr])
    return s, c
