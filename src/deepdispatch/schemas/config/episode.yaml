type: object
additionalProperties: false
required: [step_minutes, steps, blocks]
properties:
  step_minutes: {type: integer, enum: [30]}
  steps: {type: integer, minimum: 1, maximum: 48}
  blocks:
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[A-Z]+$"}
    additionalProperties: {type: string, pattern: "^([01][0-9]|2[0-3]):(00|30)$"}
