type: object
additionalProperties: false
required: [methods, sa_dqn_cases, sa_max_actions, threads]
properties:
  methods:
    type: array
    uniqueItems: true
    items: {type: string, enum: [ma_dqn, sa_dqn]}
  sa_dqn_cases:
    type: array
    uniqueItems: true
    items: {type: string, pattern: "^M[0-9]+_N[0-9]+_[A-Z]+$"}
  sa_max_actions: {type: integer, minimum: 1}
  threads: {type: integer, minimum: 1}
