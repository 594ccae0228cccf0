# Profiles compared in docs/dqn.md (merged on top of config/config.yaml by
# benchmarks/bench_train.py --config). Each is the pipeline's `improved` MA-DQN profile
# with one change; `improved` itself is the pipeline default.
train:
  profiles:
    own:            # the previous default: each aircraft's own reward only, 150k steps cap
      ma_dqn:
        reward: dollar
        learning_rate: 1.0e-3
        gamma: 1.0
        batch_size: 128
        masking: true
        double_q: true
        obs_extra: true
        keep_best: true
        eval_every_episodes: 20
        transitions: aircraft
        team_spirit: 0.0
        team_spirit_start: 0.0
        team_spirit_fraction: 0.0
        max_timesteps: 150000
    team_ramp:      # team spirit from 0 at the start to 1 at half of training
      ma_dqn:
        reward: dollar
        learning_rate: 1.0e-3
        gamma: 1.0
        batch_size: 128
        masking: true
        double_q: true
        obs_extra: true
        keep_best: true
        eval_every_episodes: 20
        transitions: aircraft
        team_spirit: 1.0
        team_spirit_start: 0.0
        team_spirit_fraction: 0.5
        max_timesteps: 150000
