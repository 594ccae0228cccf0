type: object
description: >-
  Online dispatch on sampled days (SPEC section 9); documented in
  config/README.md, defaults in config/config.yaml (= deepdispatch.stochastic.defaults).
additionalProperties: false
required: [demand, test_days, precision, seed, seeds, cases, methods, time_limit_s, mpc_saa, mpc_tuned, ma_dqn_stoch, ma_dagger, sweep]
properties:
  demand: &demand_model
    type: object
    additionalProperties: false
    required: [distribution, dispersion, sigma]
    properties:
      distribution:
        type: string
        enum: [poisson, negative_binomial]
        description: draw of each (step, route) count around the instance's demand (the mean)
      dispersion:
        type: [number, "null"]
        exclusiveMinimum: 0
        description: negative binomial k (variance = mean + mean^2 / k); null for poisson
      sigma:
        type: number
        minimum: 0
        description: sd of ln S of the day-level lognormal shock S (E[S] = 1); 0 = no shock
    if:
      properties: {distribution: {const: negative_binomial}}
    then:
      properties: {dispersion: {type: number}}
  test_days:
    type: integer
    minimum: 2
    description: the pilot's test days per case (results/scenarios/pilot/{case}.csv); the first of the case's test days
  precision:
    type: object
    additionalProperties: false
    required: [halfwidth, assurance, max_days]
    properties:
      halfwidth:
        type: [number, "null"]
        exclusiveMinimum: 0
        description: target half-width (points) of every method's 95% interval of its mean % of hindsight on every case, by Stein's two-stage rule from the pilot; null = the pilot's days
      assurance:
        type: [number, "null"]
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        description: Stein's rule with the pilot's standard deviation at its one-sided upper confidence limit of this level (Browne 1995), so each final interval is within halfwidth with about this probability; null = the pilot's s as is
      max_days:
        type: integer
        minimum: 2
        description: most test days of a case (days 0..max_days-1 of the test stream are never training days)
  seed:
    type: integer
    minimum: 0
    description: seed of the test and training day streams
  seeds:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 0}
    description: run seeds of the stage's own seeded methods (mpc_saa, ma_dqn_stoch); ma_dqn acts with the networks of every run.seeds
  cases:
    description: cases of the stage (ids of the grid); null = every case of the grid
    type: [array, "null"]
    uniqueItems: true
    items: {type: string, pattern: "^M[0-9]+_N[0-9]+_[A-Z]+$"}
  methods:
    type: array
    uniqueItems: true
    minItems: 1
    items: {type: string}  # enum: the registry's (deepdispatch.config.METHOD_ENUMS)
    contains: {const: hindsight}
    description: methods run on every day (hindsight is required, the bound of the others)
  time_limit_s:
    type: number
    exclusiveMinimum: 0
    description: HiGHS wall-clock limit of each (re-)solve, seconds
  mpc_saa:
    type: object
    additionalProperties: false
    required: [futures, cases]
    properties:
      futures:
        type: integer
        minimum: 1
        description: sampled futures K of the sample-average lookahead
      cases:
        type: [array, "null"]
        uniqueItems: true
        items: {type: string, pattern: "^M[0-9]+_N[0-9]+_[A-Z]+$"}
        description: cases mpc_saa runs on (those of the stage's cases; others are skipped); null = all of them
  mpc_tuned:
    type: object
    additionalProperties: false
    required: [days, scales]
    description: MPC planning against a scaled mean forecast, the scale chosen per case and seed on training days
    properties:
      days:
        type: integer
        minimum: 1
        description: training days every scale is played on (the seed's training-stream days, never a test day)
      scales:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0}
        description: the grid of forecast scales tried (1.0 is mpc itself); the one that earns most on average is kept
  ma_dagger:
    type: object
    additionalProperties: false
    required: [days, rounds, eval_days, cases]
    description: a shared network imitating the hindsight optimum's continuation (DAgger), per case and seed
    properties:
      cases:
        type: [array, "null"]
        uniqueItems: true
        items: {type: string, pattern: "^M[0-9]+_N[0-9]+_[A-Z]+$"}
        description: the cases ma_dagger trains and runs on (those not among the stage's cases are skipped); null = all of them
      days:
        type: integer
        minimum: 1
        description: training days played and labelled per round
      rounds:
        type: integer
        minimum: 0
        description: DAgger rounds after the first (behaviour cloning on the expert's own days)
      eval_days:
        type: integer
        minimum: 1
        description: held-out training days that rank the rounds' networks (the best is kept)
  ma_dqn_stoch:
    type: object
    additionalProperties: false
    required: [cases, eval_days, overrides]
    properties:
      cases:
        description: cases ma_dqn_stoch trains and runs on (those of the stage's cases); null = all of them
        type: [array, "null"]
        uniqueItems: true
        items: {type: string, pattern: "^M[0-9]+_N[0-9]+_[A-Z]+$"}
      eval_days:
        type: integer
        minimum: 1
        description: held-out training days on which keep-best scores a network (mean online profit)
      overrides:
        type: object
        description: ma_dqn hyperparameters that differ from train.profile's for ma_dqn_stoch (checked against the ma_dqn key set)
  sweep:
    type: object
    additionalProperties: false
    required: [cases, test_days, demands]
    properties:
      cases:
        type: array
        uniqueItems: true
        items: {type: string, pattern: "^M[0-9]+_N[0-9]+_[A-Z]+$"}
        description: cases of the dispersion sweep (grid ids)
      test_days:
        type: integer
        minimum: 1
        description: test days per case and demand model of the sweep
      demands:
        type: array
        items: *demand_model
        description: demand models of the sweep besides the main run's (Poisson)
