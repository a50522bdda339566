"""Synthetic campaign DataFrames with the runs' time-series schema, for tests, benchmarks and demos.

Safety is a known noisy function of ``narrowness_1m`` and ``od_front_1m`` so a model's fit can be
checked against the truth; every other §11 column is present with plausible values.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd

CORRIDOR_TYPES = ("corridor_w4_C8", "corridor_w4_C4", "corridor_w3_C8", "corridor_w3_C4")
SafetyFn = Callable[[int, np.ndarray, np.ndarray], np.ndarray]


def default_safety(config_index: int, narrowness: np.ndarray, od: np.ndarray) -> np.ndarray:
    """Return the noise-free synthetic safety of configuration number ``config_index``."""
    gain = 0.22 + 0.02 * (config_index % 4)
    return 0.45 + gain * np.tanh(1.5 * (narrowness - 1.6)) - (0.55 + 0.05 * (config_index % 3)) * od + 0.3 * od**2


def _smooth(rng: np.random.Generator, steps: int, mean: float, spread: float, low: float, high: float) -> np.ndarray:
    """Return a bounded AR(1) series around ``mean``."""
    x = np.empty(steps)
    x[0] = mean
    shocks = rng.normal(0.0, spread * 0.3, steps)
    for k in range(1, steps):
        x[k] = mean + 0.95 * (x[k - 1] - mean) + shocks[k]
    return np.clip(x, low, high)


def synthetic_campaign(
    *,
    configs: Sequence[str] = ("dwa_v1_a0_b0", "teb_v1_a0_b0"),
    env_types: Sequence[str] = CORRIDOR_TYPES,
    n_instances: int = 5,
    store_missions: Sequence[int] = (1, 2, 3),
    steps: int = 300,
    noise: float = 0.05,
    seed: int = 0,
    safety: SafetyFn = default_safety,
) -> pd.DataFrame:
    """Return all time steps of one run per (config, environment dataset) and per (config, store mission).

    Args:
        configs: Configuration names.
        env_types: Corridor environment types (``corridor_w<W>_C<C>``).
        n_instances: Instances per corridor type.
        store_missions: Store missions (``store_m<k>``, one instance each).
        steps: Time steps per run (0.1 s apart).
        noise: Standard deviation of the Gaussian noise added to safety before clipping to [0, 1].
        seed: Seed of everything.
        safety: Noise-free safety as a function of (config index, narrowness_1m, od_front_1m).

    Returns:
        The campaign frame with run keys and time-series columns.
    """
    rng = np.random.default_rng(seed)
    envs = [(e, i) for e in env_types for i in range(n_instances)] + [(f"store_m{m}", 0) for m in store_missions]
    frames = []
    for c_index, config in enumerate(configs):
        for env_type, instance in envs:
            width = 3.5 if env_type.startswith("store") else float(env_type.split("_w")[1].split("_")[0])
            clutter = 6.0 if env_type.startswith("store") else float(env_type.split("_C")[1])
            narrow = _smooth(rng, steps, width * 0.45 + 0.2 * instance / max(1, n_instances), 0.5, 0.3, 2 / 0.55)
            od = _smooth(rng, steps, 1.2 / clutter, 0.15, 0.0, 1.0)
            s = np.clip(safety(c_index, narrow, od) + rng.normal(0.0, noise, steps), 0.0, 1.0)
            t = np.arange(steps) * 0.1
            v = np.clip(0.5 + 0.3 * s + rng.normal(0, 0.02, steps), 0.0, 1.0)
            collided = bool(rng.random() < 0.1)
            frames.append(
                pd.DataFrame(
                    {
                        "run_id": f"{config}__{env_type}__{instance}__0",
                        "config": config,
                        "env_type": env_type,
                        "instance": instance,
                        "seed": 0,
                        "t": t,
                        "x": np.cumsum(v) * 0.1,
                        "y": np.zeros(steps),
                        "yaw": np.zeros(steps),
                        "v": v,
                        "w": np.zeros(steps),
                        "d_obs": 0.2 + narrow * 0.3,
                        "safety": s,
                        "performance": v,
                        "performance_1s": v,
                        **{
                            f"narrowness_{r}m": np.minimum(narrow * (1 + 0.3 * (r - 1)), 2 * r / 0.55)
                            for r in range(1, 5)
                        },
                        **{f"od_{r}m": np.clip(od * (1 - 0.1 * (r - 1)), 0, 1) for r in range(1, 5)},
                        "od_front_1m": od,
                        "od_front_2m": np.clip(od * 0.9, 0, 1),
                        "contact": np.r_[np.zeros(steps - 1, bool), [collided]],
                    }
                )
            )
    return pd.concat(frames, ignore_index=True)
