type: object
additionalProperties: false
required: [methods, paper_seeds, sa_dqn_cases, sa_max_actions, threads, profile, profiles, rollout]
properties:
  methods:
    type: array
    uniqueItems: true
    items: {type: string}  # enum: the registry's (deepdispatch.config.METHOD_ENUMS)
  paper_seeds:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 0}
  sa_dqn_cases:
    type: array
    uniqueItems: true
    items: {type: string, pattern: "^M[0-9]+_N[0-9]+_[A-Z]+$"}
  sa_max_actions: {type: integer, minimum: 1}
  threads: {type: integer, minimum: 1}
  rollout:
    type: object
    additionalProperties: false
    required: [methods, passes, beam, local_search_evals, local_search_kick]
    properties:
      methods:
        type: array
        uniqueItems: true
        items: {type: string}  # enum: the registry's (deepdispatch.config.METHOD_ENUMS)
      passes: {type: integer, minimum: 1}
      beam: {type: integer, minimum: 1}
      local_search_evals: {type: integer, minimum: 0}
      local_search_kick: {type: integer, minimum: 0}
  profile: {type: string, pattern: "^[a-z_][a-z0-9_]*$"}
  # profiles: generated from the hyperparameter dataclasses by
  # deepdispatch.agents.profiles.profiles_schema() (inserted by deepdispatch.config).
