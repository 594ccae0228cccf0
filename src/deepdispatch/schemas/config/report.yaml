type: object
additionalProperties: false
required: [case, method, curve_window, dpi]
properties:
  case:
    description: >-
      Worked case of the study's Figures 8-11 (training curve, dispatch decisions,
      passengers per route, financial profile); the first configured case is used when
      this one is not in the grid.
    type: string
    pattern: "^M[0-9]+_N[0-9]+_[A-Z]+$"
  method:
    description: >-
      Method whose plan the worked-case figures show; opt is used when this method does
      not run on the worked case.
    type: string
    # enum: the registry's (deepdispatch.config.METHOD_ENUMS)
  curve_window:
    description: Rolling-mean window (episodes) of the training curve; 0 = about 1/50 of the run.
    type: integer
    minimum: 0
  dpi:
    description: Resolution of the PNG figures (dots per inch).
    type: integer
    minimum: 50
    maximum: 1200
