"""Inputs stage: public data -> network, commute demand, prices -> SPEC section 8 instances.

Modules (data flows one way, top to bottom):

- :mod:`.common`      errors, clock helpers, shipped-table reader, downloads with a short timeout
- :mod:`.network`     vertiports (airportsdata, by ICAO) and WGS84 geodesic route lengths
- :mod:`.flows`       county-to-county commute flows (LODES 2019 or embedded ACS 2009-2013)
- :mod:`.departures`  share of home->work / work->home departures per 30-min bin
- :mod:`.modechoice`  conditional logit over car, transit, eVTOL; shares per county pair
- :mod:`.demand`      daily eVTOL demand per route and integer passengers per 30-min step
- :mod:`.prices`      time-of-use tariffs -> electricity price per 30-min step
- :mod:`.instances`   one instance dict per case (SPEC sections 7-8)
- :mod:`.regime`      the study regime's parameters applied to the tables
- :mod:`.calibrate`   their fit to the study's published OPT profits (the optimiser inside)
- :mod:`.bound`       the most one aircraft can earn under a parameter set (the regime's ceiling)
- :mod:`.figures`     network map, demand-by-route bars, electricity price (matplotlib, Agg)

Every error raised on bad input is an :class:`~.common.InputError` naming the file (or
config key) and the field.
"""

from .common import InputError

__all__ = ["InputError"]
