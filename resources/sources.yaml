# Registry of the external data sets of the inputs stage: one entry per data set.
# checksum: sha256 of the file as retrieved, where known (null = not yet recorded; the
# retrieve rules write <file>.sha256 beside each download under resources/downloads/).
lodes2019:
  name: LEHD Origin-Destination Employment Statistics (LODES), California OD main, all jobs (JT00), 2019
  version: LODES8
  url: https://lehd.ces.census.gov/data/lodes/LODES8/ca/od/ca_od_main_JT00_2019.csv.gz
  file: downloads/ca_od_main_JT00_2019.csv.gz
  checksum: null
  licence: U.S. Census Bureau public data (public domain, 17 U.S.C. 105)
acs2009_2013:
  name: "ACS 2009-2013 5-year, Table 1: Residence County to Workplace County Commuting Flows"
  version: 2009-2013
  url: https://www2.census.gov/programs-surveys/commuting/tables/time-series/commuting-flows/table1.xlsx
  file: acs_2009_2013_county_flows.csv   # transcribed, five counties
  checksum: null
  licence: U.S. Census Bureau public data (public domain, 17 U.S.C. 105)
nhts2017:
  name: National Household Travel Survey 2017, trip file (trippub.csv) in the CSV bundle
  version: "2017 v1.2"
  url: https://nhts.ornl.gov/assets/2016/download/csv.zip   # not verified from this machine (no network)
  file: downloads/nhts2017_csv.zip
  checksum: null
  licence: U.S. DOT FHWA public data
census2000_time_leaving_home:
  name: "Census 2000 SF3: time leaving home to go to work, United States (percent of workers 16+)"
  version: Census 2000
  url: http://www.sccommunityprofiles.org/tables/timewk00p.asp
  file: census2000_time_leaving_home.csv   # transcribed
  checksum: null
  licence: U.S. Census Bureau public data (public domain)
county_context:
  name: County population (PEP V2019), employed residents (BLS LAUS 2019), median household income (SAIPE 2018)
  version: see file header
  url: https://www.census.gov/programs-surveys/saipe.html
  file: county_context.csv   # transcribed
  checksum: null
  licence: U.S. federal public data (public domain)
county_population_2020:
  name: "2020 Census (P.L. 94-171), table P1: resident population of 14 California counties"
  version: 2020 Census
  url: https://data.census.gov/table?q=P1&g=040XX00US06$0500000
  file: county_population_2020.csv   # transcribed; the gravity model of counties beyond the five
  checksum: null
  licence: U.S. Census Bureau public data (public domain, 17 U.S.C. 105)
county_income_acs_2014_2018:
  name: "ACS 2014-2018 5-year median household income of 12 California counties (Census QuickFacts)"
  version: ACS 2014-2018
  url: https://www.census.gov/quickfacts/
  file: county_income_acs_2014_2018.csv   # transcribed from a QuickFacts mirror; the income class of counties beyond the five
  checksum: null
  licence: U.S. Census Bureau public data (public domain, 17 U.S.C. 105)
airportsdata:
  name: airportsdata (airport coordinates and names, keyed by ICAO)
  version: "20260905"   # the pinned PyPI release (pyproject.toml)
  url: https://pypi.org/project/airportsdata/
  checksum: null
  licence: MIT
plotly_geo_counties:
  name: Census cartographic boundary file cb_2016_us_county_500k, shipped in plotly-geo's package data
  version: "plotly-geo 1.0.0 (boundaries 2016)"
  url: https://pypi.org/project/plotly-geo/
  checksum: null
  licence: MIT (package); boundaries U.S. Census Bureau public domain
statsmodels_modechoice:
  name: statsmodels.datasets.modechoice (Greene & Hensher travel mode choice, 210 individuals x 4 modes)
  version: "statsmodels 0.15.0"
  url: https://www.statsmodels.org/stable/datasets/generated/modechoice.html
  checksum: null
  licence: BSD-3-Clause (statsmodels); data as distributed with Greene, Econometric Analysis
