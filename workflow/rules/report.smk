# rules: report stage
