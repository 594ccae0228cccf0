type: object
additionalProperties: false
required: [vertiports, pads, min_daily_demand]
properties:
  vertiports:
    type: array
    minItems: 2
    items:
      type: object
      additionalProperties: false
      required: [icao, county_fips]
      properties:
        icao: {type: string, pattern: "^[A-Z0-9]{3,4}$"}
        county_fips: {type: string, pattern: "^[0-9]{5}$"}
        pads: {type: integer, minimum: 1}
  pads:
    oneOf:
      - {type: "null"}
      - {type: integer, minimum: 1}
  min_daily_demand: {type: number, minimum: 0}
