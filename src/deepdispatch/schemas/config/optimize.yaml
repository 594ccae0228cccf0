type: object
additionalProperties: false
required: [solver, time_limit_s, mip_rel_gap, threads, seed]
properties:
  solver: {type: string, enum: [highs], description: "MILP solver (HiGHS via linopy)"}
  time_limit_s: {type: number, exclusiveMinimum: 0, description: "solver wall-clock limit per case, seconds"}
  mip_rel_gap: {type: number, minimum: 0, maximum: 1, description: "relative MIP gap at which HiGHS stops; 0 = proven optimum (a bound within one cent also counts)"}
  threads: {type: integer, minimum: 1, description: "HiGHS threads (and the rule's threads)"}
  seed: {type: integer, minimum: 0, description: "HiGHS random_seed"}
