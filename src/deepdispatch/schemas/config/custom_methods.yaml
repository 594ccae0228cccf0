description: >-
  Dispatchers a user adds (docs/extending.md), each run as a method of its own on the
  stages it names: NAME -> {policy: MODULE:FACTORY, seeded (default false), stages (default
  [grid, stochastic]; scale too if it should run on the scale target's cases)}. A name must
  not be one of the pipeline's methods.
type: object
propertyNames: {pattern: "^[a-z][a-z0-9_]*$"}
additionalProperties:
  type: object
  additionalProperties: false
  required: [policy]
  properties:
    policy:
      type: string
      # pattern: MODULE:FACTORY (deepdispatch.policy.POLICY_PATTERN, inserted by deepdispatch.config)
      description: MODULE:FACTORY; FACTORY(instance, seed) returns the policy (deepdispatch.policy)
    seeded:
      type: boolean
      description: one run per seed of run.seeds (the factory gets the seed), else one run with seed null
    stages:
      type: array
      minItems: 1
      uniqueItems: true
      items: {type: string}  # enum: deepdispatch.registry.STAGES (inserted by deepdispatch.config)
      description: "the stages it joins (grid: the deterministic cases; stochastic: the sampled days; scale: the full days of the scale target)"
