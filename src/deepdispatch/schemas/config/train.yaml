type: object
additionalProperties: false
required: [methods, sa_dqn_cases, sa_max_actions, threads, profile, profiles, rollout]
properties:
  methods:
    type: array
    uniqueItems: true
    items: {type: string, enum: [ma_dqn, sa_dqn]}
  sa_dqn_cases:
    type: array
    uniqueItems: true
    items: {type: string, pattern: "^M[0-9]+_N[0-9]+_[A-Z]+$"}
  sa_max_actions: {type: integer, minimum: 1}
  threads: {type: integer, minimum: 1}
  rollout:
    type: object
    additionalProperties: false
    required: [methods, passes, beam, local_search_evals, local_search_kick]
    properties:
      methods:
        type: array
        uniqueItems: true
        items: {type: string, enum: [ma_dqn, sa_dqn]}
      passes: {type: integer, minimum: 1}
      beam: {type: integer, minimum: 1}
      local_search_evals: {type: integer, minimum: 0}
      local_search_kick: {type: integer, minimum: 0}
  profile: {type: string, pattern: "^[a-z_][a-z0-9_]*$"}
  profiles:
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[a-z_][a-z0-9_]*$"}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        ma_dqn: &hyper
            type: object
            additionalProperties: false
            properties:
              reward: {type: string, enum: [paper, dollar]}
              learning_rate: {type: number, exclusiveMinimum: 0}
              gamma: {type: number, minimum: 0, maximum: 1}
              exploration_initial_eps: {type: number, minimum: 0, maximum: 1}
              exploration_final_eps: {type: number, minimum: 0, maximum: 1}
              exploration_fraction: {type: number, exclusiveMinimum: 0, maximum: 1}
              buffer_size: {type: integer, minimum: 1}
              batch_size: {type: integer, minimum: 1}
              target_update_interval: {type: integer, minimum: 1}
              net_arch: {type: array, minItems: 1, items: {type: integer, minimum: 1}}
              learning_starts: {type: integer, minimum: 0}
              train_freq: {type: integer, minimum: 1}
              gradient_steps: {type: integer, minimum: 1}
              n_steps: {type: integer, minimum: 1}
              masking: {type: boolean}
              mask_features: {type: boolean}
              double_q: {type: boolean}
              dueling: {type: boolean}
              obs_extra: {type: boolean}
              keep_best: {type: boolean}
              eval_every_episodes: {type: integer, minimum: 1}
              episodes: {type: integer, minimum: 1}
              max_timesteps: {type: integer, minimum: 0}
              transitions: {type: string, enum: [decision, aircraft]}
              team_spirit: {type: number, minimum: 0, maximum: 1}
              team_spirit_fraction: {type: number, minimum: 0, maximum: 1}
              team_spirit_start: {type: number, minimum: 0, maximum: 1}
              difference_rewards: {type: boolean}
              demo_search_evals: {type: integer, minimum: 0}
              demo_searches: {type: integer, minimum: 0}
              demo_start: {type: number, minimum: 0, maximum: 1}
              demo_every: {type: integer, minimum: 1}
              demo_rollout: {type: integer, minimum: 0}
              demo_kick: {type: integer, minimum: 0}
        sa_dqn: *hyper
