# Software environment of every rule, for `snakemake --software-deployment-method conda`
# (e.g. on a cluster without a prepared virtual environment). It installs deepdispatch
# from this checkout with its pinned dependencies (pyproject.toml); torch comes as the
# CPU build pinned there. The default run uses the current environment instead.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -e ../..
