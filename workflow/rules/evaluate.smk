# rules: evaluate stage
