# Variants of the 15 December 2026 speed study in docs/dqn.md (MA-DQN; merged on top of
# config/config.yaml by benchmarks/bench_train.py --config). `improved` trains every 16
# decisions since then; f4 is `improved` as it was before (every 4).
#   python benchmarks/bench_train.py results/instances/{M4_N15_MDB,M4_N20_MDB,M5_N20_MDB}.json \
#       --config benchmarks/configs/gradient_steps.yaml --profiles f4 f8 improved f32 \
#       --methods ma_dqn --seeds 0 1
train:
  profiles:
    f4:       # one gradient step every 4 decisions (the improved profile's earlier setting)
      base: improved
      ma_dqn: {train_freq: 4}
    f8:
      base: improved
      ma_dqn: {train_freq: 8}
    f32:
      base: improved
      ma_dqn: {train_freq: 32}
    f4ep50:   # every 4, half the episodes and half the cap
      base: improved
      ma_dqn: {train_freq: 4, episodes: 1000, max_timesteps: 75000}
    f8ep50:
      base: improved
      ma_dqn: {train_freq: 8, episodes: 1000, max_timesteps: 75000}
    f8ep67:   # every 8, two thirds of the episodes and of the cap
      base: improved
      ma_dqn: {train_freq: 8, episodes: 1333, max_timesteps: 100000}
    f8ev2:    # every 8, greedy evaluation (keep-best) every 2nd episode
      base: improved
      ma_dqn: {train_freq: 8, eval_every_episodes: 2}
    f16ev2:
      base: improved
      ma_dqn: {train_freq: 16, eval_every_episodes: 2}
    sa_f8:    # SA-DQN every 8 decisions (measured, not adopted: docs/dqn.md)
      base: improved
      sa_dqn: {train_freq: 8}
    sa_f8ev2: # SA-DQN every 8, greedy evaluation every 2nd episode
      base: improved
      sa_dqn: {train_freq: 8, eval_every_episodes: 2}
