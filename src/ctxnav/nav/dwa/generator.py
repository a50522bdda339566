"""Velocity samples and rollouts as base_local_planner's SimpleTrajectoryGenerator makes them (``use_dwa``).

``base_local_planner/src/simple_trajectory_generator.cpp`` and ``velocity_iterator.h``: the dynamic window
``v ± acc_lim·sim_period`` clipped to the limits, ``vx_samples × vth_samples`` samples evenly spaced including
both ends (0 inserted where a range crosses it), the slow-sample and ``max_vel_trans`` filters, and
``ceil(max(|v|T/sim_granularity, |ω|T/angular_sim_granularity))`` Euler steps held at the sampled speeds.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

__all__ = ["GeneratorParams", "dynamic_window", "rollout", "rollout_steps", "sample_passes_filters",
           "samples", "velocity_samples"]

# SimpleTrajectoryGenerator's tolerance on the speed filters
EPS = 1e-4


class GeneratorParams(NamedTuple):
    """The trajectory generator's parameters (ROS names; sim_period = 1 / controller_frequency)."""

    sim_time: float
    sim_granularity: float
    angular_sim_granularity: float
    sim_period: float
    min_vel_x: float
    max_vel_x: float
    max_vel_theta: float
    acc_lim_x: float
    acc_lim_theta: float
    min_vel_trans: float
    max_vel_trans: float
    min_vel_theta: float
    vx_samples: int
    vth_samples: int


@numba.njit(cache=True)
def dynamic_window(v: float, w: float, p: GeneratorParams) -> tuple[float, float, float, float]:
    """Return (v_min, v_max, ω_min, ω_max): the speeds reachable within one sim_period, clipped to the limits.

    As ROS, a speed outside the limits gives a window whose low end is above its high end; the samples then
    run from the low end down to the high end.
    """
    v_hi = min(p.max_vel_x, v + p.acc_lim_x * p.sim_period)
    v_lo = max(p.min_vel_x, v - p.acc_lim_x * p.sim_period)
    w_hi = min(p.max_vel_theta, w + p.acc_lim_theta * p.sim_period)
    w_lo = max(-p.max_vel_theta, w - p.acc_lim_theta * p.sim_period)
    return v_lo, v_hi, w_lo, w_hi


@numba.njit(cache=True)
def velocity_samples(low: float, high: float, count: int) -> np.ndarray:
    """Return ROS VelocityIterator's samples: ``max(2, count)`` from low to high by a running sum, 0 inserted."""
    if low == high:
        out = np.empty(1, dtype=np.float64)
        out[0] = low
        return out
    count = max(2, count)
    step = (high - low) / max(1, count - 1)
    out = np.empty(count + 1, dtype=np.float64)
    k = 0
    nxt = low
    for _ in range(count - 1):
        current = nxt
        nxt += step  # a running sum, as ROS (the end is set exactly below)
        out[k] = current
        k += 1
        if current < 0.0 < nxt:
            out[k] = 0.0
            k += 1
    out[k] = high
    return out[:k + 1].copy()


@numba.njit(cache=True)
def samples(v: float, w: float, p: GeneratorParams) -> tuple[np.ndarray, np.ndarray]:
    """Return the (v, ω) samples of a cycle in ROS's order (v outer, ω inner), before the filters."""
    v_lo, v_hi, w_lo, w_hi = dynamic_window(v, w, p)
    vs = velocity_samples(v_lo, v_hi, p.vx_samples)
    ws = velocity_samples(w_lo, w_hi, p.vth_samples)
    m = vs.shape[0] * ws.shape[0]
    sv = np.empty(m, dtype=np.float64)
    sw = np.empty(m, dtype=np.float64)
    k = 0
    for a in range(vs.shape[0]):
        for b in range(ws.shape[0]):
            sv[k] = vs[a]
            sw[k] = ws[b]
            k += 1
    return sv, sw


@numba.njit(cache=True)
def rollout_steps(v: float, w: float, p: GeneratorParams) -> int:
    """Return the number of rollout points ``ceil(max(|v|·T/sim_granularity, |ω|·T/angular_sim_granularity))``."""
    return int(math.ceil(max(abs(v) * p.sim_time / p.sim_granularity,
                             abs(w) * p.sim_time / p.angular_sim_granularity)))


@numba.njit(cache=True)
def sample_passes_filters(v: float, w: float, p: GeneratorParams) -> bool:
    """Return whether generateTrajectory keeps a sample (slow filter, max_vel_trans, at least one step).

    The slow filter drops samples below ``min_vel_trans`` and ``min_vel_theta`` at once; with
    ``min_vel_trans`` 0 it never fires.
    """
    vmag = abs(v)
    if (p.min_vel_trans >= 0.0 and vmag + EPS < p.min_vel_trans) and \
            (p.min_vel_theta >= 0.0 and abs(w) + EPS < p.min_vel_theta):
        return False
    if p.max_vel_trans >= 0.0 and vmag - EPS > p.max_vel_trans:
        return False
    return rollout_steps(v, w, p) > 0


@numba.njit(cache=True)
def rollout(x: float, y: float, yaw: float, v: float, w: float, p: GeneratorParams) -> np.ndarray:
    """Return the rollout points (n, 3) [x, y, yaw] of a sample held for ``sim_time``.

    Point 0 is the current pose; each next one is an Euler step of ``sim_time / n`` (ROS keeps n points,
    so the last lies at ``(n − 1)/n · sim_time``).
    """
    n = rollout_steps(v, w, p)
    out = np.empty((n, 3), dtype=np.float64)
    if n == 0:
        return out
    dt = p.sim_time / n
    for k in range(n):
        out[k, 0] = x
        out[k, 1] = y
        out[k, 2] = yaw
        x += v * math.cos(yaw) * dt
        y += v * math.sin(yaw) * dt
        yaw += w * dt
    return out
