# The Deep-Dispatch study's published figures that our tables sit beside (never targets to
# fit). Transcribed by hand from the study's LaTeX source; profits.csv and gaps.csv in this
# folder hold the per-case tables. Table and figure numbers follow the order of the floats
# in the LaTeX source (the nomenclature longtable has no caption and takes no number).
citation:
  authors: [E. Sabziyan Varnousfaderani, S. A. M. Shihab, E. F. Dulia]
  title: >-
    Deep-Dispatch: A Deep Reinforcement Learning-Based Vehicle Dispatch Algorithm for
    Advanced Air Mobility
  institution: Kent State University
  arxiv: "2312.10809"
  url: https://arxiv.org/abs/2312.10809
  short: Sabziyan Varnousfaderani, Shihab, Dulia (arXiv 2312.10809)

tables:
  action_space: {number: 1, label: table1, caption: "Action space for the single agent (M = 2, N = 2)"}
  hyperparameters: {number: 2, label: "tab:configuration", caption: "Hyperparameter settings of DQL algorithms"}
  profit_opt: {number: 3, label: "tab:Profit-optimization", caption: "Operating profit ($) achieved by the eVTOL dispatch optimization model"}
  profit_ma_dqn: {number: 4, label: "tab:Profit-DRL", caption: "Operating profit ($) achieved by multi-agent eVTOL dispatch algorithm"}
  gap_ma_dqn: {number: 5, label: "tab:error", caption: "Optimality gap of the multi-agent DQL eVTOL dispatch algorithm with respect to the optimization model"}
  profit_m3_n5: {number: 6, label: "tab:profitDRLC", caption: "Operating profit ($) for three different algorithm (N = 5, M = 3)"}
  gap_m3_n5: {number: 7, label: "tab:errorDRLC", caption: "Optimality gap of DQL algorithms (N = 5, M = 3)"}

figures:
  network_map: {number: 4, label: "fig:vertiport_network", caption: "Vertiport network in San Francisco Bay Area in California for AAM passenger transportation"}
  demand_by_route: {number: 5, label: Total-passenger, caption: "Stacked bar chart of potential passenger demand in the various routes at different times of a day"}
  electricity_price: {number: 7, label: EP, caption: "Average electricity prices in the Bay Area on June 5, 2023"}
  training_curve: {number: 8, label: Average-reward, caption: "Training curve tracking the agents' average episode rewards"}
  dispatch: {number: 9, label: Decisions, caption: "Dispatch decisions made by multi-agent DQL eVTOL dispatch algorithm"}
  passengers: {number: 10, label: Npassengers, caption: "Number of passengers transported along each route at each time step"}
  financial: {number: 11, label: profile, caption: "Financial performance profile"}

# Table 2 (tab:configuration), values as printed.
hyperparameters:
  sa_dqn:
    learning_rate: 0.00001
    discount: 0.99
    exploration: linear annealed
    initial_exploration: 1
    final_exploration: 0.02
    replay_buffer: 50000
    minibatch: 32
    target_update_interval: 500
    hidden_layers: [128, 128, 128]
  ma_dqn:
    learning_rate: 0.0005
    discount: 0.99
    exploration: linear annealed
    initial_exploration: 1
    final_exploration: 0.02
    replay_buffer: 50000
    minibatch: 32
    target_update_interval: 500
    hidden_layers: [256]

# Section "Multi-agent Deep Q-learning eVTOL Dispatch Algorithm" and the Conclusion.
gap_summary:
  ma_dqn: {min_percent: 0.23, max_percent: 4.05, mean_percent: 1.75, cases: 36}

# The worked case of Figures 8-11 and its training-curve figures (paper reward, Eq. 7/10).
worked_case:
  case: M4_N5_HDB
  ma_dqn_final_reward: 69.60
  opt_reward: 72.30

# Section "Experimental Configuration" and the Conclusion (no per-case times are published).
costs:
  opt:
    seconds_per_case: 3600
    relation: about     # about | under
    qualifier: about one hour per case on average
    hardware: Ohio Supercomputer Center, 28 cores
    software: MATLAB model solved with Gurobi 9.1.2, default settings
    note: did not converge after one day on an equivalent 4-core computer
  ma_dqn:
    seconds_per_case: 3600
    relation: under
    qualifier: under one hour per case
    hardware: 11th Gen Intel Core i5-1135G7 (2.40 GHz, 4 cores), 20 GiB memory
    software: Ray (RLlib)
  sa_dqn:
    seconds_per_case: null
    qualifier: prohibitively long for larger fleets (no figure published)
    hardware: 11th Gen Intel Core i5-1135G7 (2.40 GHz, 4 cores), 20 GiB memory
    software: Keras-RL

# The study's experimental setup (sections "eVTOL Characteristics", "Passenger Demand",
# "Electricity Price", "Experimental Configuration"), keyed like config/config.yaml so that
# the reproduction notes can list every configured value that differs from it.
setup:
  aircraft: {capacity: 4, seats: 5, battery_kwh: 140.0, range_miles: 60.0, cruise_mph: 150.0}
  economics: {fare_per_passenger_mile: 4.0, cost_per_seat_mile: 1.0}
  episode:
    step_minutes: 30
    steps: 6
    blocks: {HDB: "15:30", MDB: "09:00", LDB: "21:00"}
  grid: {M: [3, 4, 5], N: [5, 10, 15, 20], blocks: [HDB, MDB, LDB]}
  network: {pads: null}   # ceil(N / 2) pads per vertiport
  sa_dqn_cases: [M3_N5_HDB, M3_N5_MDB, M3_N5_LDB]
  data_sources:
    commute_flows: LEHD LODES 2019 (home -> work trips per county pair)
    departure_times: National Household Travel Survey departure-time distribution
    mode_choice: mixed conditional logit of Rimjha et al. (2021), eVTOL fare $4 per mile
    electricity: mean of PG&E, Alameda Municipal Power and Silicon Valley Clean Energy time-of-use rates, 5 June 2023
  solver: Gurobi 9.1.2 (MATLAB), default settings
  rl_library: {sa_dqn: Keras-RL, ma_dqn: Ray RLlib}
  reward: paper (Eq. 7 and 10, normalised)
