type: object
description: >-
  The study regime: instances built with parameters fitted so that our OPT
  profits match the study's published ones (deepdispatch.inputs.regime, .calibrate);
  target `snakemake --cores 2 study_regime`. Documented in config/README.md.
additionalProperties: false
required: [parameters, fit, methods]
properties:
  parameters:
    description: >-
      null: fit the parameters; a parameter set: use it (no fit). Every block of the grid
      and every demand group must be given (checked in deepdispatch.config.validate_config).
    oneOf:
      - type: "null"
      - type: object
        additionalProperties: false
        required: [demand, route_length_factor, range_factor, price_supplier, prices]
        properties:
          demand:
            type: object
            minProperties: 1
            additionalProperties:
              type: object
              minProperties: 1
              propertyNames: {pattern: "^(base|v[0-9]+)$"}
              additionalProperties: {type: number, exclusiveMinimum: 0}
          route_length_factor: {type: number, exclusiveMinimum: 0}
          range_factor: {type: number, exclusiveMinimum: 0}
          price_supplier: {type: [string, "null"]}
          prices:
            type: object
            additionalProperties: {type: number, exclusiveMinimum: 0}
  fit:
    type: object
    additionalProperties: false
    required: [demand_bounds, route_length_bounds, range_bounds, price_supplier, price_bounds, passes, grid, refine, tolerance]
    properties:
      demand_bounds: &bounds
        type: array
        minItems: 2
        maxItems: 2
        items: {type: number, exclusiveMinimum: 0}
        description: lower and upper bound of every demand multiplier
      route_length_bounds:
        oneOf: [{type: "null"}, *bounds]
        description: bounds of the route-length factor; null = lengths as measured (not fitted)
      range_bounds:
        oneOf: [{type: "null"}, *bounds]
        description: >-
          bounds of the range factor (range x factor at the same battery: less energy per
          mile; at most 1.25, where a flight at the range would take a whole step); null = not fitted
      price_supplier:
        type: [string, "null"]
        description: the supplier of prices.suppliers whose null prices are implied; null = none
      price_bounds: *bounds
      passes: {type: integer, minimum: 1}
      grid: {type: integer, minimum: 3}
      refine: {type: integer, minimum: 0}
      tolerance:
        type: number
        exclusiveMinimum: 0
        description: a case is within tolerance when |our OPT - study OPT| <= tolerance x study OPT
  methods:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string}  # enum: the registry's (deepdispatch.config.METHOD_ENUMS)
    description: methods run on the study regime's instances (opt always; each only where the default run has it)
