"""deepdispatch: open reproduction of the Deep-Dispatch eVTOL dispatch study.

Data flows one way: raw inputs -> tables -> instances -> solvers/agents -> plans ->
tables/figures. The dynamics of SPEC section 4 live in :mod:`deepdispatch.dynamics`.
"""

__version__ = "0.1.0"
