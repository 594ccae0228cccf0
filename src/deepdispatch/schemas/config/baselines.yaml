type: object
additionalProperties: false
required: [methods]
properties:
  methods:
    type: array
    uniqueItems: true
    items: {type: string, enum: [greedy, random]}
