# rules: baselines stage
