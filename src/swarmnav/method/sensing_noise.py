"""The random draws of imperfect sensing, as pure functions of where and when they happen.

Every draw is a hash (SplitMix64) of the scenario's seed, the control tick, the sensing
follower, the sensed agent and the stream (the component of a displacement, or the dropout
coin), so a run gives the same draws in any order, on any number of threads, and a robot flown
on its own can be fed exactly the displacements the engine's robot sensed. Compiled with
Numba; callable from Python too.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

DROPOUT_STREAM = 6
"""Stream of the coin that decides whether a detection is missed (0-5 make the noise)."""

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_MIX3 = np.uint64(0xD6E8FEB86659FD93)


@njit(cache=True)
def _finalise(x):
    x = (x ^ (x >> np.uint64(30))) * _MIX1
    x = (x ^ (x >> np.uint64(27))) * _MIX2
    return x ^ (x >> np.uint64(31))


@njit(cache=True, inline="always")
def _pair_key(seed, tick, follower, agent):
    """The hash of (seed, tick, follower, agent) that every stream of that detection shares."""
    x = _finalise(np.uint64(seed) * _GOLDEN + np.uint64(tick))
    x = _finalise(x ^ (np.uint64(follower) * _MIX1))
    return _finalise(x ^ (np.uint64(agent) * _MIX2))


@njit(cache=True, inline="always")
def _stream_uniform(key, stream):
    """The uniform draw in (0, 1) of ``stream`` of the detection hashed to ``key``."""
    x = _finalise(key ^ (np.uint64(stream) * _MIX3 + _GOLDEN))
    return (np.float64(x >> np.uint64(11)) + 0.5) * (1.0 / 9007199254740992.0)


@njit(cache=True, inline="always")
def _stream_gaussian(key, component):
    """The standard normal draw (Box-Muller) of one component (0, 1, 2) of the detection hashed
    to ``key``."""
    u1 = _stream_uniform(key, 2 * component)
    u2 = _stream_uniform(key, 2 * component + 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True)
def uniform(seed, tick, follower, agent, stream):
    """A uniform draw in (0, 1) for ``follower`` sensing ``agent`` at control tick ``tick``."""
    return _stream_uniform(_pair_key(seed, tick, follower, agent), stream)


@njit(cache=True)
def gaussian(seed, tick, follower, agent, component):
    """A standard normal draw (Box-Muller) for one component (0, 1, 2) of the displacement of
    ``agent`` sensed by ``follower`` at ``tick``."""
    return _stream_gaussian(_pair_key(seed, tick, follower, agent), component)


@njit(cache=True)
def missed(seed, tick, follower, agent, dropout):
    """Whether ``follower`` misses its detection of ``agent`` at ``tick`` (probability
    ``dropout``)."""
    if dropout <= 0.0:
        return False
    return uniform(seed, tick, follower, agent, DROPOUT_STREAM) < dropout


@njit(cache=True)
def noisy(seed, tick, follower, agent, dx, dy, dz, noise):
    """The displacement ``(dx, dy, dz)`` (m) as sensed with Gaussian noise of standard
    deviation ``noise`` (m) on each component."""
    if noise <= 0.0:
        return dx, dy, dz
    key = _pair_key(seed, tick, follower, agent)
    return (
        dx + noise * _stream_gaussian(key, 0),
        dy + noise * _stream_gaussian(key, 1),
        dz + noise * _stream_gaussian(key, 2),
    )


@njit(cache=True)
def quiet_threshold(size, noise):
    """The threshold of :func:`is_quiet` for noise of standard deviation ``noise`` (m) and a
    size ``size`` (m)."""
    return math.exp(-0.5 * (size / noise) ** 2)


@njit(cache=True)
def is_quiet(seed, tick, follower, agent, threshold):
    """Whether the noise that :func:`noisy` adds to the displacement of ``agent`` sensed by
    ``follower`` at ``tick`` is certainly smaller (in norm) than the size that gave
    ``threshold`` (:func:`quiet_threshold`). Each Box-Muller component is at most
    ``noise * sqrt(-2 ln u1)`` in size, so the norm is at most ``noise * sqrt(-2 ln(u1_x u1_y
    u1_z))``: three of the six uniforms, and no logarithm."""
    key = _pair_key(seed, tick, follower, agent)
    product = _stream_uniform(key, 0) * _stream_uniform(key, 2) * _stream_uniform(key, 4)
    return product > threshold
