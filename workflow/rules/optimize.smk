# rules: optimize stage
