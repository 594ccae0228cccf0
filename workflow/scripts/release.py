"""The finished run as a publication bundle (deepdispatch.release): results/release/.

params: version (the package's), config (the run's: the defaults with every --configfile and
--config of the run merged in).
input: every output of the default target (rule all), so that the bundle is of a finished run.
output: tarball (code, config, resources/, the lock), tables/, figures/, report (the HTML
report of `snakemake --report`, made here by a second Snakemake on the same workflow,
directory and config), zenodo (.zenodo.json), sums (SHA256SUMS over all of it).
"""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

from deepdispatch.logs import script_logging
from deepdispatch.release import write_checksums, write_release

with script_logging(snakemake) as log:
    # the checkout: workflow/scripts/ -> ../..
    root = Path(snakemake.scriptdir).resolve().parents[1]
    out = snakemake.output
    dest = Path(out.sums).parent
    made = write_release(root, "results", dest, snakemake.params.version)
    log.info("%s: %d source files; %d tables, %d figures", made["tarball"], made["members"],
             len(made["tables"]), len(made["figures"]))
    # The report of this run: its config given to a second Snakemake, which reads the
    # finished outputs and the run's records and changes nothing.
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "config.yaml"
        config.write_text(yaml.safe_dump(json.loads(json.dumps(snakemake.params.config))))
        cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(root / "Snakefile"),
               "--directory", os.getcwd(), "--configfile", str(config), "--nolock",
               "--report", str(out.report)]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise RuntimeError(f"snakemake --report failed:\n{(res.stdout + res.stderr)[-4000:]}")
    sums = write_checksums(dest)
    size = sum(p.stat().st_size for p in dest.rglob("*") if p.is_file())
    log.info("%s: %d files, %.1f MB in all", sums, len(sums.read_text().splitlines()), size / 1e6)
