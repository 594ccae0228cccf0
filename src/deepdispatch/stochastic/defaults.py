"""Names and default settings of the stochastic stage (no heavy imports: the CLI reads them).

:data:`DEFAULTS` is the stage's configuration as the package uses it outside the pipeline
(``deepdispatch online``); ``config/config.yaml``'s ``stochastic:`` section holds the same
values (tested), and ``config/README.md`` documents each key.
"""

from __future__ import annotations

from typing import Any

from deepdispatch import registry

__all__ = ["ONLINE_METHODS", "METHODS", "SEEDED_METHODS", "TRAINED_METHODS", "DEFAULTS"]

# The stage's methods (deepdispatch.registry, stage "stochastic"), in display order.
METHODS = registry.names("stochastic")
ONLINE_METHODS = registry.names("stochastic", online=True)  # all but the hindsight bound
# act with a training run (its directory)
TRAINED_METHODS = registry.names("stochastic", trained=True)
# mpc_saa: its K futures are drawn with the run's seed; the trained methods: one network per seed
SEEDED_METHODS = frozenset(registry.names("stochastic", seeded=True))

DEFAULTS: dict[str, Any] = {
    "demand": {"distribution": "poisson", "dispersion": None, "sigma": 0.0},
    "test_days": 100,
    "precision": {"halfwidth": 1.0, "assurance": 0.9, "max_days": 1000},
    "seed": 0,
    "seeds": [0],
    "cases": None,
    "methods": list(METHODS),
    "time_limit_s": 60,
    "mpc_saa": {"futures": 10, "cases": ["M4_N10_HDB", "M4_N10_MDB", "M4_N10_LDB"]},
    "mpc_tuned": {"days": 30, "scales": [0.9, 1.0, 1.1, 1.2, 1.3, 1.4]},
    "ma_dagger": {"days": 120, "rounds": 4, "eval_days": 10,
                  "cases": ["M4_N10_HDB", "M4_N10_MDB", "M4_N10_LDB"]},
    "ma_dqn_stoch": {"cases": None, "eval_days": 10,
                     "overrides": {"eval_every_episodes": 10, "max_timesteps": 75000}},
    "sweep": {
        "cases": ["M4_N10_HDB", "M4_N10_MDB", "M4_N10_LDB"],
        "test_days": 30,
        "demands": [{"distribution": "negative_binomial", "dispersion": 10.0, "sigma": 0.0},
                    {"distribution": "negative_binomial", "dispersion": 2.0, "sigma": 0.0}],
    },
}
