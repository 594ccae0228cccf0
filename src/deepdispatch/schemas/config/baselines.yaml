type: object
additionalProperties: false
required: [methods]
properties:
  methods:
    type: array
    uniqueItems: true
    items: {type: string}  # enum: the registry's (deepdispatch.config.METHOD_ENUMS)
