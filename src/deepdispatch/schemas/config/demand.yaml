type: object
additionalProperties: false
required: [flows, departures, modechoice]
properties:
  flows:
    type: object
    additionalProperties: false
    required: [source]
    properties:
      source: {type: string, enum: [auto, lodes2019, acs2009_2013]}
  departures:
    type: object
    additionalProperties: false
    required: [source, nhts_states, nhts_cbsas, return_shift_hours]
    properties:
      source: {type: string, enum: [auto, nhts2017, census2000]}
      nhts_states: {type: array, minItems: 1, items: {type: string, pattern: "^[A-Z]{2}$"}}
      nhts_cbsas:
        oneOf:
          - {type: "null"}
          - {type: array, items: {type: string, pattern: "^[0-9]{5}$"}}
      return_shift_hours: {type: number, minimum: 0, maximum: 24, multipleOf: 0.5}
  modechoice:
    type: object
    additionalProperties: false
    required: [coefficients, applied_asc, transfer_penalty_ovt_minutes, income_classes, attributes]
    properties:
      coefficients:
        type: object
        additionalProperties: false
        required: [source]
        properties:
          source: {type: string, enum: [estimate, config]}
          citation: {type: string}
          values:
            type: object
            additionalProperties: false
            properties:
              ivt_per_min: {type: number, maximum: 0}
              ovt_per_min: {type: number, maximum: 0}
              cost_per_usd_low: {type: number, exclusiveMaximum: 0}
              cost_per_usd_mid: {type: number, exclusiveMaximum: 0}
              cost_per_usd_high: {type: number, exclusiveMaximum: 0}
      applied_asc:
        type: object
        additionalProperties: false
        required: [car, transit, evtol]
        properties:
          car: {type: number}
          transit: {type: number}
          evtol: {type: number}
      transfer_penalty_ovt_minutes: {type: number, minimum: 0}
      income_classes:
        type: object
        additionalProperties: false
        required: [low_below, high_at_or_above]
        properties:
          low_below: {type: number, exclusiveMinimum: 0}
          high_at_or_above: {type: number, exclusiveMinimum: 0}
      attributes:
        type: object
        additionalProperties: false
        required: [road_circuity, car, transit, evtol]
        properties:
          road_circuity: {type: number, minimum: 1}
          car:
            type: object
            additionalProperties: false
            required: [cost_per_mile_usd, speed_mph, ovt_min]
            properties:
              cost_per_mile_usd: {type: number, minimum: 0}
              speed_mph: {type: number, exclusiveMinimum: 0}
              ovt_min: {type: number, minimum: 0}
          transit:
            type: object
            additionalProperties: false
            required: [fare_usd, speed_mph, access_egress_min, wait_min, transfers, transfer_wait_min]
            properties:
              fare_usd: {type: number, minimum: 0}
              speed_mph: {type: number, exclusiveMinimum: 0}
              access_egress_min: {type: number, minimum: 0}
              wait_min: {type: number, minimum: 0}
              transfers: {type: integer, minimum: 0}
              transfer_wait_min: {type: number, minimum: 0}
          evtol:
            type: object
            additionalProperties: false
            required: [access_egress_min, processing_min]
            properties:
              access_egress_min: {type: number, minimum: 0}
              processing_min: {type: number, minimum: 0}
