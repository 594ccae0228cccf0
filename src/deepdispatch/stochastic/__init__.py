"""Uncertain demand (SPEC section 9): sampled days, online dispatch on them, scored
against each day's hindsight optimum.

Modules, in the order data flows:

- :mod:`.scenarios`: the demand model (Poisson / negative binomial around the instance's
  mean, optional day-level lognormal shock), seeded test and training streams;
- :mod:`.scenario_files`: scenario files (write, read with named errors) and the instance
  of one day;
- :mod:`.online`: the online-policy interface and its runner (non-anticipative by
  construction), the fixed-plan and greedy policies;
- :mod:`.mpc`: the rolling-horizon optimisers (``mpc``, ``mpc_saa``) on one exact flow
  model per case, re-solved (not rebuilt) at every step;
- :mod:`.trained`: the trained MA-DQN networks online (``ma_dqn``, ``ma_dqn_stoch``) and
  ``ma_dqn_stoch``'s training on sampled days;
- :mod:`.methods`: every method on the same days (``hindsight`` included);
- :mod:`.day_plans`: the methods' day plan files (write, read, replay) and per-day rows;
- :mod:`.summary`: the collected table, the hindsight-bound check and the summary table;
- :mod:`.figures`: the stage's figures.
"""
