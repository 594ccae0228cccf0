type: object
additionalProperties: false
required: [M, N, blocks]
properties:
  M:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 2, maximum: 5}
  N:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 1}
  blocks:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string}
