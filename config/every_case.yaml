# The uncertain-demand stage with its two costliest methods on every case of the stage,
# not only on the three cases config/config.yaml gives them: mpc_saa (the sample-average
# lookahead, the strongest online reference) and ma_dagger (the network imitating the
# hindsight optimum). Everything else is the default run's.
# Use: snakemake --cores 2 stochastic --configfile config/every_case.yaml
# What it adds to the default run, and what mpc_saa earns on every case:
# docs/benchmarks/learn_from_optimiser.md, "MPC-SAA on every case".
stochastic:
  mpc_saa:
    cases: null
  ma_dagger:
    cases: null
