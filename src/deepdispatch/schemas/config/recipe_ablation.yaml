type: object
description: >-
  The study's recipe (profile paper, MA-DQN) with one unstated choice changed at a time, on
  a fixed subset of cases, seeds and regimes; target `snakemake --cores 2 recipe_ablation`
  (workflow/rules/recipe_ablation.smk). Documented in config/README.md.
additionalProperties: false
required: [cases, seeds, regimes, variants]
properties:
  cases:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, pattern: "^M[0-9]+_N[0-9]+_[A-Z]+$"}
    description: case ids of the grid (checked in deepdispatch.config.validate_config)
  seeds:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 0}
  regimes:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, enum: [default, study_regime]}
    description: >-
      default: the instances of our inputs; study_regime: those of the study regime
      (its fit runs first)
  variants:
    type: array
    minItems: 1
    items:
      type: object
      additionalProperties: false
      required: [name, changes]
      properties:
        name: {type: string, pattern: "^[a-z][a-z0-9_]*$"}
        changes:
          type: object
          description: >-
            ma_dqn hyperparameters changed from the paper profile (checked against the
            hyperparameter schema in deepdispatch.config.validate_config)
