# rules: train stage
