# deepdispatch: the full Deep-Dispatch study (SPEC sections 1-7).
# Every key is documented in config/README.md and validated against the schema files
# src/deepdispatch/schemas/config/<section>.yaml when the workflow starts.

run:
  name: study
  # Seeds of the seeded methods (random baseline, MA-DQN, SA-DQN and their rollouts).
  # Tables report mean and standard deviation over seeds and a 95% bootstrap interval
  # of the mean gap over (case, seed).
  seeds: [0, 1, 2]

network:
  # Vertiports 1..5 of the study, in order; a network of size M uses the first M.
  # Coordinates come from the airportsdata package (keyed by ICAO).
  vertiports:
    - {icao: KRHV, county_fips: "06085"}
    - {icao: KHAF, county_fips: "06081"}
    - {icao: KOAK, county_fips: "06001"}
    - {icao: KTCY, county_fips: "06077"}
    - {icao: KC83, county_fips: "06013"}
  # Pads of each vertiport without its own `pads:` (e.g. {icao: KOAK, county_fips: "06001",
  # pads: 2}): null gives ceil(N / 2) (the study); an integer overrides.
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
  # Methods trained by the pipeline; sa_dqn* only on sa_dqn_cases. ma_dqn / sa_dqn train
  # with train.profile; ma_dqn_paper / sa_dqn_paper are the study's own recipe (profile
  # paper), reported beside them.
  methods: [ma_dqn, ma_dqn_paper, sa_dqn, sa_dqn_paper]
  # Seeds of the *_paper methods (the other seeded methods train run.seeds).
  paper_seeds: [0]
  sa_dqn_cases: [M3_N5_HDB, M3_N5_MDB, M3_N5_LDB]
  # The joint-action agent refuses any case whose (M+1)^N exceeds this.
  sa_max_actions: 5000
  threads: 1
  # Plan improvement by rollout (deepdispatch.agents.rollout): each trained network's
  # greedy policy is the base policy of a fortified rollout from the same placement; the
  # plans are reported as methods ma_dqn_rollout / sa_dqn_rollout beside the greedy ones.
  rollout:
    methods: [ma_dqn, sa_dqn]   # trained methods to improve; [] turns rollout off
    passes: 3                   # searches along the incumbent plan (stops when one finds nothing)
    beam: 1                     # plans kept per decision (1 = the rollout algorithm)
    local_search_evals: 60000   # then a local search of the plan (deepdispatch.localsearch), at most
                                # this many plans scored; 0 = none
    local_search_kick: 0        # > 0: iterated local search, kicks of this many random cells, until
                                # the budget is spent (0: stop at the first local optimum)
  # Hyperparameter profile the pipeline trains with: `paper` (the study's table) or
  # `improved` (paper + the changes measured in docs/dqn.md). Both are defined, every key,
  # in src/deepdispatch/agents/profiles.py; config/README.md lists their values.
  profile: improved
  # Overrides only: {profile: {ma_dqn: {key: value}, sa_dqn: {...}}}; a new profile name
  # also needs `base: paper|improved`. Empty: the package profiles as defined.
  profiles: {}

# Dispatchers of your own (docs/extending.md), each run as a method beside the pipeline's:
# NAME: {policy: MODULE:FACTORY, seeded: false, stages: [grid, stochastic]} (seeded and
# stages optional, with these defaults); MODULE importable from PYTHONPATH or the working
# directory. Empty: the pipeline's methods only.
custom_methods: {}

# --- inputs stage: data sources, commute demand, electricity prices ---------
# Every value below is documented, with its source or rationale, in config/README.md.
data:
  # A primary-source download (auto mode) gives up after this many seconds, so an offline
  # machine falls back to the embedded tables at once.
  download_timeout_s: 5

demand:
  flows:
    # auto: LODES 2019 if it downloads, else the embedded ACS 2009-2013 county flows.
    source: auto          # auto | lodes2019 | acs2009_2013
  departures:
    # auto: NHTS 2017 trip records if they download, else the embedded Census 2000 table.
    source: auto          # auto | nhts2017 | census2000
    nhts_states: [CA]
    # San Francisco-Oakland-Hayward, San Jose-Sunnyvale-Santa Clara, Stockton-Lodi
    nhts_cbsas: ["41860", "41940", "44700"]
    # census2000 only: work->home curve = home->work curve shifted by this (assumption:
    # 8-hour working day + 1-hour meal break).
    return_shift_hours: 9
  modechoice:
    # estimate: conditional logit estimated on statsmodels' bundled modechoice data.
    coefficients: {source: estimate}
    # Constants applied to Bay Area commuting (assumption: the estimation sample's
    # intercity constants do not transfer; 0 = no unobserved preference for any mode).
    applied_asc: {car: 0.0, transit: 0.0, evtol: 0.0}
    # Extra out-of-vehicle minutes per transfer beyond its wait (assumption: none; no
    # transferable estimate offline).
    transfer_penalty_ovt_minutes: 0
    # County median household income (SAIPE 2018) -> class; splits the five counties at
    # their natural gaps (63.6k | 101.5k-101.7k | 122.9k-125.9k).
    income_classes: {low_below: 80000, high_at_or_above: 115000}
    attributes:
      road_circuity: 1.2          # road / great-circle distance, U.S. (Ballou et al. 2002)
      car:
        cost_per_mile_usd: 0.58   # IRS standard mileage rate 2019 (Notice 2019-02)
        speed_mph: 35             # assumption: peak-period door-to-door average
        ovt_min: 5                # assumption: walk to/from parked car
      transit:
        fare_usd: 8.0             # assumption: one-way cross-county rail/bus fare
        speed_mph: 25             # assumption: average in-vehicle speed incl. stops
        access_egress_min: 20     # assumption: walk/drive to and from stations
        wait_min: 10              # assumption: half of a 20-min headway
        transfers: 1              # assumption: one transfer between county systems
        transfer_wait_min: 10     # assumption: half of a 20-min headway
      evtol:
        access_egress_min: 30     # assumption: 15 min to the vertiport + 15 min from it
        processing_min: 10        # assumption: check-in and boarding

prices:
  date: "2023-06-05"   # Monday, summer weekday (the study's day)
  suppliers:
    amp_ev_tou:
      supplier: Alameda Municipal Power
      schedule: TOU rate for EV owners
      source_url: https://www.alamedamp.com/393/TOU-Time-of-Use-Rate-for-EV-Owners
      effective_date: null          # page undated
      status: verified (periods and prices)
      periods:
        - {name: peak, hours: [["17:00", "21:00"]], price_per_kwh: 0.50}
        - {name: off_peak, hours: [["00:00", "17:00"], ["21:00", "24:00"]], price_per_kwh: 0.1517}
    pge_bev:
      supplier: PG&E
      schedule: BEV-1 / BEV-2 (business EV charging), summer (1 Jun - 30 Sep)
      source_url: https://www.pge.com/tariffs/assets/pdf/tariffbook/ELEC_SCHEDS_BEV.pdf
      effective_date: "2023-03-01"  # rates in force on 5 June 2023 were those of 1 Mar 2023
      status: periods verified; prices not found (null)
      periods:
        - {name: super_off_peak, hours: [["09:00", "14:00"]], price_per_kwh: null}
        - {name: peak, hours: [["16:00", "21:00"]], price_per_kwh: null}
        - {name: off_peak, hours: [["00:00", "09:00"], ["14:00", "16:00"], ["21:00", "24:00"]], price_per_kwh: null}
    svce:
      supplier: Silicon Valley Clean Energy
      schedule: generation-only schedules paralleling PG&E's (PG&E delivery applies)
      source_url: https://svcleanenergy.org/
      effective_date: null
      status: missing (no periods or prices found)
      periods: []

# --- report stage: tables, figures, snakemake --report ------------------------
report:
  # Worked case of the study's Figures 8-11 (training curve, dispatch decisions, passengers
  # per route, financial profile); the first configured case when it is not in the grid.
  case: M4_N5_HDB
  # Method whose plan those figures show (opt when it does not run on the case).
  method: ma_dqn
  # Rolling-mean window of the training curve in episodes; 0 = about 1/50 of the run.
  curve_window: 0
  # PNG resolution (dots per inch); every figure is also written as PDF.
  dpi: 300

# --- stochastic stage: online dispatch on sampled days (SPEC section 9) -------
# Part of the default run; alone: `snakemake --cores 2 stochastic`. Every key is documented in config/README.md; the same values are the package's
# defaults (deepdispatch.stochastic.defaults, tested).
stochastic:
  demand:
    distribution: poisson   # poisson | negative_binomial (around the instance's demand)
    dispersion: null        # negative_binomial: k, variance = mean + mean^2 / k
    sigma: 0.0              # sd of ln S, S = a day's lognormal shock (mean 1); 0 = none
  test_days: 100            # the pilot's days per case: Stein's two-stage rule adds days
  precision:                # ... until every 95% CI of mean % of hindsight is +-halfwidth
    halfwidth: 1.0          # points; null = the pilot's days only
    assurance: 0.9          # ... with this probability: the pilot's s at its 90% upper limit
    max_days: 1000          # most test days of a case
  seed: 0                   # seed of the test and training day streams
  seeds: [0]                # run seeds of mpc_saa and ma_dqn_stoch (ma_dqn: every run.seeds)
  cases: null               # null = every case of the grid
  methods: [hindsight, opt_plan, mpc, mpc_saa, mpc_tuned, ma_dqn, ma_dqn_stoch, ma_dagger, greedy]
  time_limit_s: 60          # HiGHS limit of each (re-)solve, seconds
  mpc_saa:
    futures: 10             # sampled futures K of the lookahead (training-stream days)
    cases: [M4_N10_HDB, M4_N10_MDB, M4_N10_LDB]
  # MPC with a learned forecast: the scale of the mean forecast that earns most on training days
  mpc_tuned:
    days: 30                # training days each scale is played on
    scales: [0.9, 1.0, 1.1, 1.2, 1.3, 1.4]
  # A network imitating the hindsight optimum from the states it reaches (DAgger)
  ma_dagger:
    days: 120               # training days labelled per round
    rounds: 4               # DAgger rounds after the first (behaviour cloning)
    eval_days: 10           # held-out training days ranking the rounds' networks
    cases: [M4_N10_HDB, M4_N10_MDB, M4_N10_LDB]   # behind mpc on all 12 cases measured
  # MA-DQN trained on sampled training days (train.profile's ma_dqn otherwise)
  ma_dqn_stoch:
    cases: null             # null = every case of the stage
    eval_days: 10           # held-out training days keep-best scores a network on
    overrides:              # ma_dqn hyperparameters that differ for ma_dqn_stoch
      eval_every_episodes: 10      # the profile's is for one day
      max_timesteps: 75000         # half the profile's cap: the stage's 20-minute budget
  # Dispersion sweep: every method again on these cases under each demand model below
  # (Poisson is the main run's), for the regret-vs-dispersion figure.
  sweep:
    cases: [M4_N10_HDB, M4_N10_MDB, M4_N10_LDB]
    test_days: 30
    demands:
      - {distribution: negative_binomial, dispersion: 10.0, sigma: 0.0}
      - {distribution: negative_binomial, dispersion: 2.0, sigma: 0.0}

# --- scale: a full operating day and a larger Bay Area network ---------------
# Not in the default run. Case ids M{M}_N{N}_DAY; a case uses the first M vertiports of the
# scale network (network.vertiports, then these), one public-use airport per county;
# counties beyond the study's five get modelled flows (gravity model) and rescaled incomes,
# recorded as extrapolations. Every key is documented in config/README.md.
scale:
  vertiports:
    - {icao: KDVO, county_fips: "06041"}   # Gnoss Field, Novato (Marin)
    - {icao: KAPC, county_fips: "06055"}   # Napa County Airport (Napa)
    - {icao: KWVI, county_fips: "06087"}   # Watsonville Municipal (Santa Cruz)
    - {icao: KVCB, county_fips: "06095"}   # Nut Tree, Vacaville (Solano)
    - {icao: KMOD, county_fips: "06099"}   # Modesto City-County (Stanislaus)
    - {icao: KO69, county_fips: "06097"}   # Petaluma Municipal (Sonoma)
    - {icao: KSAC, county_fips: "06067"}   # Sacramento Executive (Sacramento)
  day: {start: "06:00", steps: 36}         # 06:00-24:00
  cases: [M5_N20_DAY, M5_N50_DAY, M8_N50_DAY, M8_N100_DAY, M12_N50_DAY, M12_N100_DAY]
  # The scale stage (target `scale`): every method on every scale case, scored as % of the
  # optimiser's certified upper bound (results/tables/scale.csv).
  methods: [opt, rolling, greedy, random, ma_dqn]
  seeds: [0]                # of the seeded methods (random, ma_dqn)
  rolling: {window: 10, commit: 5, time_limit_s: 20}   # method `rolling`; also opt's MIP start
  optimize: {time_limit_s: 120}                        # the whole-day model, from that start

# --- study regime: the demand, lengths and prices implied by the study's OPT ---
# `snakemake --cores 2 study_regime` (not in the default run). Parameters fitted so that our
# exact optima match the study's published OPT profits (Table 3): labelled as implied by the
# study's results, never observed. Every key is documented in config/README.md.
study_regime:
  parameters: null          # null: fit them; or {demand, route_length_factor, range_factor, price_supplier, prices}
  fit:
    demand_bounds: [0.25, 8.0]        # every demand multiplier (block x route group)
    route_length_bounds: [0.9, 1.1]   # the global route-length factor; null = not fitted
    range_bounds: [1.0, 1.2]          # the range factor (same battery); null = not fitted
    price_supplier: pge_bev           # its null-priced periods are implied; null = prices as configured
    price_bounds: [0.05, 1.0]         # $/kWh
    passes: 3                         # cycles of the coordinate search
    grid: 7                           # grid points of each 1-D search
    refine: 5                         # golden-section steps after the grid
    tolerance: 0.05                   # "within 5%" of the study's OPT (the regime's target)
  methods: [opt, greedy, ma_dqn, ma_dqn_rollout, sa_dqn, sa_dqn_rollout]

# --- the study's recipe, one unstated choice at a time ---
# `snakemake --cores 2 recipe_ablation` (not in the default run). MA-DQN with the study's
# recipe (profile paper) and each variant's overrides, on these cases and seeds, in each
# regime; every run evaluates its greedy plan after every episode, so each gives two rows:
# the final network (the recipe as published) and the best evaluated one (keep-best).
# Every key is documented in config/README.md.
recipe_ablation:
  # one case per (M, N), the blocks in turn: spans M, N and the blocks
  cases: [M3_N5_HDB, M3_N10_MDB, M3_N15_LDB, M3_N20_HDB, M4_N5_MDB, M4_N10_LDB,
          M4_N15_HDB, M4_N20_MDB, M5_N5_LDB, M5_N10_HDB, M5_N15_MDB, M5_N20_LDB]
  seeds: [0, 1, 2]
  regimes: [default, study_regime]   # our instances; the study regime's (its target's fit)
  # each: a name and the ma_dqn hyperparameters it changes from the `paper` profile
  variants:
    - {name: recipe, changes: {}}                       # the recipe as ma_dqn_paper trains it
    - {name: dollar_reward, changes: {reward: dollar}}  # dollars, not the study's Eq. 7/10
    # left out of the default for their cost (docs/recipe_ablation.md), e.g. the study's
    # Algorithms 1-2 read literally: a gradient step per decision, no warm-up
    # - {name: study_updates, changes: {train_freq: 1, learning_starts: 32}}
