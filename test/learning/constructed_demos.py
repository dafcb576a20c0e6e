"""A constructed dataset whose pre- and post-conditions are known by construction."""

from __future__ import annotations

import numpy as np

from bt_learner_ros.data.dataset import Demonstration


def constructed(n_demos: int = 4, seed: int = 0) -> list[Demonstration]:
    """Two actions A, B of 20 samples each; every feature is uniform noise in [0, 1] except:

    - ``pre_a``: 0.5 in every demonstration during the first 5 samples of A (pre-condition of A);
    - ``post_a``: 0.2 in the last 5 samples of A (post-condition of A);
    - ``modes_b``: in the first 5 samples of B, 0.0 in half of the demonstrations and 0.5 in the
      other half (high variance, but two tight clusters: SSD finds it, VAD does not);
    - ``ramp``: the same ramp (0.02 per sample) in every demonstration plus an offset of +-0.04
      per demonstration: VAD = 0.0016 everywhere, VWD = 0.004 inside the action.
    """
    rng = np.random.default_rng(seed)
    names = ["noise", "pre_a", "post_a", "modes_b", "ramp"]
    demos = []
    for i in range(n_demos):
        values = rng.uniform(0, 1, (40, len(names)))
        values[:5, 1] = 0.5
        values[15:20, 2] = 0.2
        values[20:25, 3] = 0.0 if i % 2 else 0.5
        values[:, 4] = 0.02 * np.arange(40) + (0.04 if i % 2 else -0.04)
        labels = np.array(["A"] * 20 + ["B"] * 20, dtype=object)
        demos.append(Demonstration("p", f"d{i}", np.arange(40) * 0.1, labels, names, values))
    return demos
