type: object
additionalProperties: false
required: [fare_per_passenger_mile, cost_per_seat_mile]
properties:
  fare_per_passenger_mile: {type: number, minimum: 0}
  cost_per_seat_mile: {type: number, minimum: 0}
