type: object
additionalProperties: false
required: [capacity, seats, battery_kwh, range_miles, cruise_mph]
properties:
  capacity: {type: integer, minimum: 1}
  seats: {type: integer, minimum: 1}
  battery_kwh: {type: number, exclusiveMinimum: 0}
  range_miles: {type: number, exclusiveMinimum: 0}
  cruise_mph: {type: number, exclusiveMinimum: 0}
