"""Figures of the inputs stage (matplotlib, Agg backend; PNG at 300 dpi and PDF).

Colours: Okabe & Ito (2008) colour-blind-safe palette.
"""

from __future__ import annotations

from pathlib import Path

import _plotly_geo
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from deepdispatch.palette import OKABE_ITO  # noqa: E402
from deepdispatch.style import figure_style, save_figure  # noqa: E402

__all__ = ["PALETTE", "NAD83", "county_polygons", "state_county_polygons", "plot_network_map",
           "plot_demand_by_route", "plot_electricity_price", "save"]

# The project's one palette (deepdispatch.palette), as a list: the seven colours, then black.
PALETTE = [c for k, c in OKABE_ITO.items() if k != "black"] + [OKABE_ITO["black"]]


def save(fig, paths: list[str | Path]) -> None:
    """Save ``fig`` as PNG (300 dpi) and PDF with the project's saver.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure; closed afterwards.
    paths : list of str or Path
        ``[png, pdf]``.
    """
    save_figure(fig, *paths)


def county_shapefile() -> Path:
    """The Census cartographic boundary file (cb_2016_us_county_500k) shipped by plotly-geo.

    Returns
    -------
    Path
        The ``.shp`` file inside the installed plotly-geo package.
    """
    return Path(_plotly_geo.__file__).parent / "package_data" / "cb_2016_us_county_500k.shp"


NAD83 = "EPSG:4269"  # the Census cartographic boundary files' datum (plotly-geo ships no .prj)


def state_county_polygons(states: list[str]):
    """Every county of the given states, read offline with geopandas.

    Parameters
    ----------
    states : list of str
        States, 2-digit FIPS.

    Returns
    -------
    geopandas.GeoDataFrame
        The counties, GEOID = 5-digit FIPS, CRS NAD83.
    """
    import geopandas as gpd  # local: about 0.9 s to import, only the county maps need it

    gdf = gpd.read_file(county_shapefile(),
                        where=f"STATEFP IN ({','.join(repr(s) for s in sorted(states))})")
    return gdf if gdf.crs is not None else gdf.set_crs(NAD83)


def county_polygons(fips: list[str]):
    """The given counties' polygons.

    Parameters
    ----------
    fips : list of str
        Counties, 5-digit FIPS.

    Returns
    -------
    geopandas.GeoDataFrame
        The counties (GEOID = 5-digit FIPS, CRS NAD83).
    """
    gdf = state_county_polygons(sorted({f[:2] for f in fips}))
    return gdf[gdf["GEOID"].isin(fips)].reset_index(drop=True)


@figure_style()
def plot_network_map(vertiports: pd.DataFrame, routes: pd.DataFrame, daily: pd.DataFrame,
                     min_daily_demand: float, paths: list[str | Path]) -> None:  # fmt: skip
    """County outlines, vertiports labelled with id and ICAO, feasible routes (width ~ demand).

    Parameters
    ----------
    vertiports : pandas.DataFrame
        The vertiports: id, icao, lat, lon, county_fips.
    routes : pandas.DataFrame
        The route table (:func:`deepdispatch.inputs.network.route_table`).
    daily : pandas.DataFrame
        Daily demand per route (:func:`deepdispatch.inputs.demand.daily_route_demand`).
    min_daily_demand : float
        Routes within range with at least this daily demand are drawn (the feasible ones).
    paths : list of str or Path
        ``[png, pdf]``.
    """
    gdf = county_polygons(sorted(vertiports["county_fips"].unique()))
    fig, ax = plt.subplots(figsize=(7, 6))
    gdf.plot(ax=ax, facecolor="#f2f2f2", edgecolor="0.4", linewidth=0.8)
    for _, c in gdf.iterrows():
        pt = c.geometry.representative_point()
        ax.annotate(c["NAME"], (pt.x, pt.y), ha="center", fontsize=8, color="0.35", style="italic")
    r = routes.merge(daily[["origin", "destination", "daily_passengers"]],
                     on=["origin", "destination"])
    r = r[r["within_range"] & (r["daily_passengers"] >= min_daily_demand)]
    pos = vertiports.set_index("id")[["lon", "lat"]]
    top = max(1, int(r["daily_passengers"].max())) if len(r) else 1
    drawn = set()
    for x in r.itertuples():
        key = tuple(sorted((x.origin, x.destination)))
        both = r[(r.origin == x.destination) & (r.destination == x.origin)]
        pax = x.daily_passengers + (int(both["daily_passengers"].iloc[0]) if len(both) else 0)
        if key in drawn:
            continue
        drawn.add(key)
        a, b = pos.loc[x.origin], pos.loc[x.destination]
        ax.plot([a.lon, b.lon], [a.lat, b.lat], color=PALETTE[4], lw=0.8 + 3.0 * pax / (2 * top),
                alpha=0.8, zorder=2)
    ax.scatter(vertiports["lon"], vertiports["lat"], s=60, color=PALETTE[5], edgecolor="k",
               zorder=3)
    for v in vertiports.itertuples():
        ax.annotate(f"{v.id} {v.icao}", (v.lon, v.lat), xytext=(5, 5), textcoords="offset points",
                    fontsize=9, weight="bold")
    ax.set_xlabel("longitude (deg)")
    ax.xaxis.set_major_locator(MaxNLocator(5))  # keep the tick labels apart at 300 dpi
    ax.set_ylabel("latitude (deg)")
    ax.set_title("Vertiport network; lines = feasible routes (width ~ daily eVTOL demand, "
                 "both directions)", fontsize=9)
    ax.set_aspect(1 / np.cos(np.deg2rad(vertiports["lat"].mean())))
    save(fig, paths)


@figure_style()
def plot_demand_by_route(demand: pd.DataFrame, vertiports: pd.DataFrame, routes: pd.DataFrame,
                         blocks: dict[str, str], steps: int,
                         paths: list[str | Path]) -> None:  # fmt: skip
    """Stacked bars of passengers per route per half-hour through the day; blocks shaded.

    Parameters
    ----------
    demand : pandas.DataFrame
        Passengers per route and bin (:func:`deepdispatch.inputs.demand.demand_by_step`).
    vertiports : pandas.DataFrame
        The vertiports (not drawn).
    routes : pandas.DataFrame
        The route table; routes within range with any passengers are drawn.
    blocks : dict[str, str]
        Demand block name -> start time "HH:MM".
    steps : int
        Half-hour steps of a block (the shaded width).
    paths : list of str or Path
        ``[png, pdf]``.
    """
    inr = routes[routes["within_range"]][["origin", "destination"]]
    d = demand.merge(inr, on=["origin", "destination"])
    tot = d.groupby(["origin", "destination"])["passengers"].sum()
    keep = tot[tot > 0].index
    piv = d.pivot_table(index="bin", columns=["origin", "destination"], values="passengers",
                        aggfunc="sum").fillna(0)
    piv = piv[[c for c in piv.columns if c in keep]]
    colors = (PALETTE * 4 + list(plt.get_cmap("tab20").colors))[: piv.shape[1]]
    hatches = ["", "//", "..", "xx"]
    fig, ax = plt.subplots(figsize=(12, 4.5))
    bottom = np.zeros(len(piv))
    for i, col in enumerate(piv.columns):
        ax.bar(piv.index + 0.5, piv[col].to_numpy(), bottom=bottom, width=0.85, color=colors[i],
               hatch=hatches[(i // len(PALETTE)) % 4], edgecolor="white", linewidth=0.3,
               label=f"r{col[0]}{col[1]}")  # fmt: skip
        bottom += piv[col].to_numpy()
    top = bottom.max() if len(bottom) else 1
    for name, start in blocks.items():
        h, m = map(int, start.split(":"))
        b0 = (h * 60 + m) // 30
        ax.axvspan(b0, b0 + steps, color="0.5", alpha=0.12, zorder=0)
        ax.text(b0 + steps / 2, top * 1.03, name, ha="center", va="bottom", fontsize=9,
                weight="bold")
    ax.set_xlim(0, 48)
    ax.set_ylim(0, top * 1.12 + 1)
    ax.set_xticks(range(0, 49, 4), [f"{h:02d}:00" for h in range(0, 25, 2)])
    ax.set_xlabel("time of day (half-hour steps)")
    ax.set_ylabel("eVTOL passengers per 30 min")
    ax.legend(ncol=2, fontsize=7, title="route", title_fontsize=8, bbox_to_anchor=(1.01, 1),
              loc="upper left")
    ax.set_title("Potential eVTOL passenger demand by route (routes within range); shaded: "
                 "demand blocks", fontsize=10)
    save(fig, paths)


@figure_style()
def plot_electricity_price(prices: pd.DataFrame, suppliers: list[str], blocks: dict[str, str],
                           steps: int, paths: list[str | Path]) -> None:  # fmt: skip
    """Mean price per half-hour step, with each supplier that has a price as a thin line.

    Parameters
    ----------
    prices : pandas.DataFrame
        One row per bin: price_per_kwh (the mean) and a column per supplier
        (:func:`deepdispatch.inputs.prices.price_table`).
    suppliers : list of str
        The supplier columns; one without any price is left out.
    blocks : dict[str, str]
        Demand block name -> start time "HH:MM".
    steps : int
        Half-hour steps of a block (the shaded width).
    paths : list of str or Path
        ``[png, pdf]``.
    """
    fig, ax = plt.subplots(figsize=(10, 4))
    x = np.arange(len(prices) + 1)
    for i, s in enumerate(suppliers):
        v = prices[s].to_numpy(float)
        if np.isfinite(v).any():
            ax.step(x, np.append(v, v[-1]), where="post", lw=1, ls="--", color=PALETTE[(i + 1) % 8],
                    label=s)
    v = prices["price_per_kwh"].to_numpy(float)
    ax.step(x, np.append(v, v[-1]), where="post", lw=2.2, color=PALETTE[7], label="mean (E(t))")
    top = np.nanmax(v)
    for name, start in blocks.items():
        h, m = map(int, start.split(":"))
        b0 = (h * 60 + m) // 30
        ax.axvspan(b0, b0 + steps, color="0.5", alpha=0.12, zorder=0)
        ax.text(b0 + steps / 2, top * 1.05, name, ha="center", fontsize=9, weight="bold")
    ax.set_xlim(0, 48)
    ax.set_ylim(0, top * 1.15)
    ax.set_xticks(range(0, 49, 4), [f"{h:02d}:00" for h in range(0, 25, 2)])
    ax.set_xlabel("time of day")
    ax.set_ylabel("electricity price ($/kWh)")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("Electricity price, Monday 5 June 2023 (mean over suppliers with a "
                 "price in force)", fontsize=10)
    save(fig, paths)
