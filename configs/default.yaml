# cnnav default experiment: the paper's values (Arena et al. 2009) as settled by SPEC.md.
# Every key is optional; `cnnav config show` prints the resolved config with every default,
# `cnnav config schema` the JSON Schema. Override one value with --set, e.g. --set rdcnn.dt=0.02
seed: 0
arena: three_rooms   # a bundled arena (cnnav/arenas/); or a file, relative to this file
output_dir: runs
checkpoint_every: 1000  # [actions] cnnav learn saves model.json + state.json this often (0: at the end)

rdcnn:            # SPEC §4, Eq. 1
  mu: -0.7
  eps: 1.1
  s: 0.9
  d1: 0.05
  d2: 15.0
  integrator: etd2  # etd2 (ETD2RK, linear region exact) or euler (needs dt <= 0.01)
  dt: 0.2           # [time units]
  check_every: 2    # test the settle condition every 2 steps
  t_max: 400.0
  deriv_tol: 0.01
  x2_init: 0.005

sensing:          # SPEC §3
  bins: 10
  theta_min: -3.0
  theta_max: 3.0
  m0: 0.5
  aging: 0.999
  inputs: six       # six (F, L, R, T, O, P) or two_obstacle (only L, R into C(1,4), C(4,1): Fig. 3(b))
  monotone: false   # true: every SN stays an increasing function of its input (§2.3.4)

learning:         # SPEC §5
  sigma0: 0.3          # SPEC §5 had 1.0; chosen on validation seeds 100-109 (docs/reproduction.md)
  lam: 0.99
  eps: 0.1
  beta: 0.1
  stop_sigma: 1.0e-4
  stop_window: 1000
  stop_targets: 5000
  max_actions: 15000
  weights: clip        # clip (SPEC §5) | simplex (sum k = weight_sum after every update)
  weight_sum: 1.0
  targets: places      # places (random order over the arena's targets) | random (random free points)
  target_clearance_m: 0.4
  signal: drf          # drf (the paper's DRF) | task (reward.task: the learned-task policy, docs/baselines.md)

reward:           # SPEC §7
  h_o: 1.0
  h_a: 10.0
  h_p: 10.0
  task:                # the task reward (cnnav's; the baselines' default, docs/baselines.md)
    target_bonus: 10.0   # per target found
    progress_per_m: 1.0  # per metre of geodesic distance to the active target won
    contact_penalty: 1.0 # per contact event
    step_cost: 0.01      # per action

behaviours:       # SPEC §6
  max_turn_deg: 90.0
  forward_m: 0.25
  fixed: {k_o: 0.05, k_a: 0.35, k_p: 0.2}

robot:            # SPEC §8 (sonar ring geometry: see `cnnav config show`)
  sonar:
    left: [1, 2]
    front: [3, 4]
    right: [5, 6]
    min_m: 0.15
    max_m: 5.0
    beam_deg: 30.0
    rays: 5
    noise_m: 0.03   # [m] std of sonar noise. The paper's simulator (MobileSim) has noisy sonars;
                    # without noise the world is deterministic and the fixed and random
                    # policies get caught in limit cycles (fixed P0: unfinished after 2,000
                    # actions for every seed; with 0.03 m: 542-927 actions, seeds 0-3)
  target:
    range_m: 3.0
    cone_deg: 90.0
    occluded: false

test:
  sequences:
    P0: [1, 2, 3, 4, 5, 6]
    P1: [2, 4, 6, 1, 3, 5]
    P2: [1, 3, 5, 2, 4, 6]
    P3: [3, 5, 2, 4, 6, 1]
  max_actions: 2000
  second_arena: second_arena   # Table 4: ten headings in an arena never learned in
  third_arena: third_arena     # Table 5: the same protocol in a third one (null: none)

baseline:         # the deep-RL baselines: SAC, PPO (Stable-Baselines3) on cnnav/NavArena-v0, pip install 'cnnav[rl]' (docs/baselines.md)
  steps: null          # training budget [actions]; null: learning.max_actions (the motor map's)
  reward: task         # task (target bonus, geodesic progress, contact and step costs: reward.task) | drf | rf
  episode_actions: null  # a training episode's cap; null: test.max_actions
  evaluation: both     # compare plays a policy deterministically (NAME), sampled (NAME-stoch), or both
  curve_points: 5      # compare --baselines: the learning curve's test points per learner (0: none)
  ppo:                 # PPO hyperparameters: SB3's defaults
    n_steps: 2048
    batch_size: 64
    n_epochs: 10
    learning_rate: 3.0e-4
    gamma: 0.99
  sac:                 # SAC hyperparameters: SB3's defaults but train_freq (docs/baselines.md)
    learning_rate: 3.0e-4
    buffer_size: 1000000
    learning_starts: 100
    batch_size: 256
    tau: 0.005
    gamma: 0.99
    train_freq: 4        # SB3's default is 1: a quarter of the gradient steps, measured (docs/baselines.md)
    gradient_steps: 1

link:             # the P3-AT / MobileSim link (SPEC §9); an action is driven by velocity commands
  speed_mm_s: 500      # top speeds of an action [mm/s], [deg/s] (also sent as SETV / SETRV)
  turn_deg_s: 180
  accel_mm_s2: null    # accelerations: null = the robot's own (its CONFIG packet's); a value
  decel_mm_s2: null    # is sent to the robot (SETA / SETRA) and overrides it
  accel_deg_s2: null
  decel_deg_s2: null
  lag_s: null          # the command lag [s]; null: 0.2 over TCP (MobileSim), 0.05 over serial
  heading_tol_deg: 2.0 # an action ends within these of its goal
  distance_tol_mm: 10.0
