# rules: inputs stage
