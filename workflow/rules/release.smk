# rules: the publication bundle of a finished run (deepdispatch.release).
# Target: `snakemake --cores 1 release` after the run (it needs every output of `all`, and
# runs what is missing first): results/release/ with the source tarball (code, config,
# resources/, requirements/lock.txt), the tables, the figures, the HTML report,
# .zenodo.json and SHA256SUMS (`cd results/release && sha256sum -c SHA256SUMS`).
# Library: src/deepdispatch/release.py; script: workflow/scripts/release.py.
# Uses rule all of the Snakefile (included after it).

from deepdispatch import __version__ as DEEPDISPATCH_VERSION

RELEASE = "results/release"


rule release:
    input:
        rules.all.input,
    output:
        tarball=f"{RELEASE}/deepdispatch-{DEEPDISPATCH_VERSION}-source.tar.gz",
        tables=directory(f"{RELEASE}/tables"),
        figures=directory(f"{RELEASE}/figures"),
        report=f"{RELEASE}/report.html",
        zenodo=f"{RELEASE}/.zenodo.json",
        sums=f"{RELEASE}/SHA256SUMS",
    log:
        "results/logs/release.log",
    benchmark:
        "results/benchmarks/release.tsv"
    params:
        version=DEEPDISPATCH_VERSION,
        config=config,  # the run's, for the report (workflow/scripts/release.py)
        code=code_param(SCRIPTS / "release.py"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=20,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/release.py"
