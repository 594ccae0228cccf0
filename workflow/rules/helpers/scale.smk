# Helpers of the scale stage (workflow/rules/scale.smk): the runs of every method on every
# scale case (scale.methods and the user's methods that join the stage x scale.cases, seeded
# methods x scale.seeds).

SCALE_METHODS = list(config["scale"]["methods"]) + [n for n, m in CUSTOM.items() if "scale" in m.stages]


def scale_paths(kind):
    """Paths of every scale run (kind: 'plans' or 'rows'), in case, method, seed order."""
    out = []
    for c in SCALE_CASE_IDS:
        for m in SCALE_METHODS:
            if m in SEEDED_METHODS:
                out += [f"results/{kind}/{m}/seed{s}/{c}.csv" for s in config["scale"]["seeds"]]
            else:
                out.append(f"results/{kind}/{m}/{c}.csv")
    return out
