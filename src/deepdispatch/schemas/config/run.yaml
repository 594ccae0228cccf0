type: object
additionalProperties: false
required: [name, seeds]
properties:
  name: {type: string, minLength: 1}
  seeds:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 0}
