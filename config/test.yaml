# A tiny run for CI and smoke tests: one case, short training. Merged on top of
# config/config.yaml with `snakemake --configfile config/test.yaml`.
run:
  name: test
  seeds: [0]

grid:
  M: [3]
  N: [5]
  blocks: [HDB]

train:
  methods: [ma_dqn, sa_dqn, ma_dqn_paper, sa_dqn_paper]
  sa_dqn_cases: [M3_N5_HDB]
  # Short searches: a tenth of the default run's (every kind of search still runs).
  rollout: {local_search_evals: 6000}
  # Short training (a few seconds per run): the test run checks the plumbing, not gaps.
  profiles:
    improved:
      ma_dqn: {episodes: 150, learning_starts: 300, eval_every_episodes: 10}
      sa_dqn: {episodes: 300, learning_starts: 300, eval_every_episodes: 20, demo_search_evals: 3000}
    paper:
      ma_dqn: {episodes: 150, learning_starts: 300}
      sa_dqn: {episodes: 300, learning_starts: 300}

# The stochastic stage (part of `all`) on the one case: a few days, every method, the
# sweep under one more demand model; the plumbing, not the statistics.
stochastic:
  test_days: 3
  precision: {halfwidth: 1.0, max_days: 5}   # the pilot's 3 days, then up to 2 more
  mpc_saa: {futures: 2, cases: [M3_N5_HDB]}
  mpc_tuned: {days: 2, scales: [1.0, 1.2]}
  ma_dqn_stoch: {eval_days: 2}
  ma_dagger: {days: 2, rounds: 1, eval_days: 2, cases: [M3_N5_HDB]}
  sweep:
    cases: [M3_N5_HDB]
    test_days: 2
    demands:
      - {distribution: negative_binomial, dispersion: 2.0, sigma: 0.0}

# The recipe ablation on the one case: both regimes, both variants of the default.
recipe_ablation:
  cases: [M3_N5_HDB]
  seeds: [0]
