type: object
additionalProperties: false
required: [vertiports, day, cases, methods, seeds, rolling, optimize]
properties:
  vertiports:
    type: array
    items:
      type: object
      additionalProperties: false
      required: [icao, county_fips]
      properties:
        icao: {type: string, pattern: "^[A-Z0-9]{3,4}$"}
        county_fips: {type: string, pattern: "^[0-9]{5}$"}
        pads: {type: integer, minimum: 1}
  day:
    type: object
    additionalProperties: false
    required: [start, steps]
    properties:
      start: {type: string, pattern: "^([01][0-9]|2[0-3]):(00|30)$"}
      steps: {type: integer, minimum: 1, maximum: 48}
  cases:
    type: array
    items: {type: string, pattern: "^M[1-9][0-9]*_N[1-9][0-9]*_DAY$"}
  methods:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string}  # enum: the registry's (deepdispatch.config.METHOD_ENUMS)
    contains: {const: opt}
  seeds:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 0}
  rolling:
    type: object
    additionalProperties: false
    required: [window, commit, time_limit_s]
    properties:
      window: {type: integer, minimum: 1, description: "steps optimised per solve"}
      commit: {type: integer, minimum: 1, description: "steps committed per solve (<= window)"}
      time_limit_s: {type: number, exclusiveMinimum: 0, description: "HiGHS limit per window, seconds"}
  optimize:
    type: object
    additionalProperties: false
    required: [time_limit_s]
    properties:
      time_limit_s: {type: number, exclusiveMinimum: 0, description: "HiGHS limit of the whole-day model, seconds"}
