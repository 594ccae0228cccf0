type: object
additionalProperties: false
required: [download_timeout_s]
properties:
  download_timeout_s: {type: number, exclusiveMinimum: 0, maximum: 600}
