# deepdispatch: the full Deep-Dispatch study (SPEC sections 1-7).
# Every key is documented in config/README.md and validated against
# src/deepdispatch/schemas/config.schema.yaml when the workflow starts.

run:
  name: study
  # Seeds of the seeded methods (random baseline, MA-DQN, SA-DQN). With several,
  # tables report mean and standard deviation over seeds.
  seeds: [0]

network:
  # Vertiports 1..5 of the study, in order; a network of size M uses the first M.
  # Coordinates come from the airportsdata package (keyed by ICAO).
  vertiports:
    - {icao: KRHV, county_fips: "06085"}
    - {icao: KHAF, county_fips: "06081"}
    - {icao: KOAK, county_fips: "06001"}
    - {icao: KTCY, county_fips: "06077"}
    - {icao: KC83, county_fips: "06013"}
  # null: every vertiport gets ceil(N / 2) pads (the study); an integer overrides.
  pads: null
  # A directed route is feasible when its length <= range and its daily demand >= this.
  min_daily_demand: 1

aircraft:
  capacity: 4          # passengers C
  seats: 5             # seats flown for the operating cost (C + pilot)
  battery_kwh: 140.0   # B_max
  range_miles: 60.0
  cruise_mph: 150.0

economics:
  fare_per_passenger_mile: 4.0   # rho
  cost_per_seat_mile: 1.0        # rho_o

episode:
  step_minutes: 30
  steps: 6
  # Start time of step 0 of each demand block (the study's Fig. of demand).
  blocks:
    HDB: "15:30"
    MDB: "09:00"
    LDB: "21:00"

# The experiment grid of SPEC section 7: one case per (M, N, block).
grid:
  M: [3, 4, 5]
  N: [5, 10, 15, 20]
  blocks: [HDB, MDB, LDB]

optimize:
  solver: highs
  time_limit_s: 600
  mip_rel_gap: 0.0
  threads: 1
  seed: 0

baselines:
  methods: [greedy, random]

train:
  # Methods trained by the pipeline; sa_dqn only on sa_dqn_cases.
  methods: [ma_dqn, sa_dqn]
  sa_dqn_cases: [M3_N5_HDB, M3_N5_MDB, M3_N5_LDB]
  # The joint-action agent refuses any case whose (M+1)^N exceeds this.
  sa_max_actions: 5000
  threads: 1
