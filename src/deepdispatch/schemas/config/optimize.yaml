type: object
additionalProperties: false
required: [solver, time_limit_s, mip_rel_gap, threads, seed]
properties:
  solver: {type: string, enum: [highs]}
  time_limit_s: {type: number, exclusiveMinimum: 0}
  mip_rel_gap: {type: number, minimum: 0, maximum: 1}
  threads: {type: integer, minimum: 1}
  seed: {type: integer, minimum: 0}
