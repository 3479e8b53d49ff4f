"""Counter-based randomness: every draw is a pure function of its key.

A draw is keyed by ``(seed, control step, restart, iteration, candidate, parameter, stream)``.
The host folds the first four words into a 32-bit step key (:func:`step_key`); the kernel folds in
candidate, parameter and stream with the same MurmurHash3 mixing rounds.  Nothing depends on the
thread that evaluates a candidate, so 1 or 2 CPU threads and CUDA draw the same candidates.

* ``uniform`` in (0, 1]: ``((h >> 8) + 1) * 2^-24`` of the hash ``h``;
* ``normal`` for parameter ``p``: Box-Muller on the pair ``q = p // 2`` (uniforms of streams 0 and
  1 of ``(candidate, q)``), ``sqrt(-2 ln u1) cos(2 pi u2)`` for even ``p`` and ``... sin(...)``
  for odd ``p`` -- both outputs used, so one log per two parameters;
* the per-candidate perturbation scale ``sigma`` (the paper: "randomly") is log-uniform in
  ``[sigma_min, sigma_max]``, drawn from parameter word ``n_theta``, stream 2.
"""

from __future__ import annotations

import numpy as np

C1, C2, C3, C4, C5, C6 = 0xCC9E2D51, 0x1B873593, 0xE6546B64, 0x85EBCA6B, 0xC2B2AE35, 0x9747B28C
M32 = np.uint64(0xFFFFFFFF)
_C1, _C2, _C3, _C4, _C5 = (np.uint64(c) for c in (C1, C2, C3, C4, C5))


def _u32(x) -> np.ndarray:
    return np.asarray(x).astype(np.uint64) & M32


def _rotl(x: np.ndarray, r: int) -> np.ndarray:
    return ((x << np.uint64(r)) | (x >> np.uint64(32 - r))) & M32


def mix(h, k) -> np.ndarray:
    """One MurmurHash3 body round (uint32 arithmetic, computed in uint64 and masked)."""
    h, k = _u32(h), _u32(k)
    k = (k * _C1) & M32
    k = _rotl(k, 15)
    k = (k * _C2) & M32
    h = h ^ k
    h = _rotl(h, 13)
    return (h * np.uint64(5) + _C3) & M32


def fmix(h) -> np.ndarray:
    """MurmurHash3 finaliser."""
    h = _u32(h)
    h ^= h >> np.uint64(16)
    h = (h * _C4) & M32
    h ^= h >> np.uint64(13)
    h = (h * _C5) & M32
    h ^= h >> np.uint64(16)
    return h


def step_key(seed: int, step: int, restart: int, iteration: int = 0) -> int:
    """32-bit key of one (seed, control step, restart, iteration) batch."""
    h = C6
    for w in (seed, step, restart, iteration):
        h = mix(h, int(w) & 0xFFFFFFFF)
    return int(fmix(h))


def hash_u32(key: int, cand, param, stream) -> np.ndarray:
    h = mix(mix(mix(key, cand), param), stream)
    return fmix(h)


def uniform(key: int, cand, param, stream) -> np.ndarray:
    """float32 uniform in (0, 1]."""
    h = hash_u32(key, cand, param, stream)
    return ((h >> np.uint64(8)) + np.uint64(1)).astype(np.float32) * np.float32(2.0**-24)


def normal(key: int, cand, param) -> np.ndarray:
    param = np.asarray(param).astype(np.uint64)
    q = param >> np.uint64(1)
    u1 = uniform(key, cand, q, 0).astype(np.float64)
    u2 = uniform(key, cand, q, 1).astype(np.float64)
    r = np.sqrt(-2.0 * np.log(u1))
    return np.where(param & np.uint64(1), r * np.sin(2.0 * np.pi * u2), r * np.cos(2.0 * np.pi * u2))


def sigma(key: int, cand, n_theta: int, sigma_min: float, sigma_max: float) -> np.ndarray:
    u = uniform(key, cand, n_theta, 2).astype(np.float64)
    lo, hi = np.log(sigma_min), np.log(sigma_max)
    return np.exp(lo + u * (hi - lo))


def candidates(
    key: int, theta_inc: np.ndarray, n: int, sigma_min: float, sigma_max: float
) -> np.ndarray:
    """The n candidates of one batch: row 0 is the incumbent, row i is
    ``theta_inc + sigma_i * eps_i``, ``eps_i ~ N(0, I)`` (float32 like the kernels)."""
    theta_inc = np.asarray(theta_inc, dtype=np.float32)
    p = theta_inc.shape[0]
    cand = np.arange(n, dtype=np.uint64)[:, None]
    par = np.arange(p, dtype=np.uint64)[None, :]
    eps = normal(key, cand, par)
    sig = sigma(key, cand[:, 0], p, sigma_min, sigma_max)
    out = (theta_inc[None, :] + sig[:, None] * eps).astype(np.float32)
    out[0] = theta_inc
    return out
