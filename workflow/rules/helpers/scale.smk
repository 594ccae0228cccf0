# Helpers of the scale stage (workflow/rules/scale.smk): the runs of every method on every
# scale case (scale.methods x scale.cases, seeded methods x scale.seeds).


def scale_paths(kind):
    """Paths of every scale run (kind: 'plans' or 'rows'), in case, method, seed order."""
    out = []
    for c in SCALE_CASE_IDS:
        for m in config["scale"]["methods"]:
            if m in SEEDED_METHODS:
                out += [f"results/{kind}/{m}/seed{s}/{c}.csv" for s in config["scale"]["seeds"]]
            else:
                out.append(f"results/{kind}/{m}/{c}.csv")
    return out
