type: object
additionalProperties: false
required: [date, suppliers]
properties:
  date: {type: string, pattern: "^[0-9]{4}-[0-9]{2}-[0-9]{2}$"}
  suppliers:
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[a-z][a-z0-9_]*$"}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [supplier, schedule, source_url, effective_date, status, periods]
      properties:
        supplier: {type: string}
        schedule: {type: string}
        source_url: {type: string}
        effective_date:
          oneOf: [{type: "null"}, {type: string}]
        status: {type: string}
        periods:
          type: array
          items:
            type: object
            additionalProperties: false
            required: [name, hours, price_per_kwh]
            properties:
              name: {type: string}
              hours:
                type: array
                minItems: 1
                items:
                  type: array
                  minItems: 2
                  maxItems: 2
                  items: {type: string, pattern: "^([01][0-9]|2[0-4]):[0-5][0-9]$"}
              price_per_kwh:
                oneOf: [{type: "null"}, {type: number, minimum: 0}]
