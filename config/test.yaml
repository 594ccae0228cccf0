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
  methods: [ma_dqn, sa_dqn]
  sa_dqn_cases: [M3_N5_HDB]
