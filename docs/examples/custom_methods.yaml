# A config that adds the dispatcher of docs/examples/busiest_route.py (docs/extending.md);
# give it after the config it extends, with the module on PYTHONPATH:
#   PYTHONPATH=docs/examples snakemake --cores 2 --configfile config/test.yaml docs/examples/custom_methods.yaml
custom_methods:
  busiest_route: {policy: "busiest_route:make"}
