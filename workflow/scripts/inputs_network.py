"""Vertiport table and route lengths (deepdispatch.inputs.network)."""

from deepdispatch.inputs.network import check_counties, route_table, vertiport_table
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    vps = vertiport_table(snakemake.params.vertiports)
    check_counties(vps)
    routes = route_table(vps, float(snakemake.params.range_miles))
    log.warning("network: coordinates from airportsdata (ICAO %s); lengths WGS84 geodesic (pyproj)",
                list(vps["icao"]))
    vps.to_csv(snakemake.output.vertiports, index=False)
    routes.to_csv(snakemake.output.routes, index=False)
    log.info("%d vertiports, %d directed routes, %d within range", len(vps), len(routes),
             int(routes["within_range"].sum()))
