# The study's primary (online) data sources instead of the embedded offline defaults.
# Use: snakemake --cores 2 --configfile config/online.yaml
# The retrieve rules download into resources/downloads/ and record each file's sha256
# (see resources/sources.yaml); the run stops with a clear error if a download fails.
demand:
  flows:
    source: lodes2019     # LEHD LODES 2019 OD main JT00 (block pairs summed to counties)
  departures:
    source: nhts2017      # NHTS 2017 trip records, weekday commute trips, 30-min bins
