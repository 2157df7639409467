# humanoid from scratch in one run: the recipe the shipped walk (iteration 7191) ended on after its
# stages (training log §5b → §24a: sigma 0.05, horizon 24 + state clip, velocity 3.0, energy 0.5, weight
# average), with three changes its fine-tunes could not make last (training log §32): the release's
# 32-step horizon, speed goals to 3.0 m/s and target postures asked from the first iteration.
base: humanoid.yaml

env:
  kwargs:
    goal_sampling:           # collection goals: half the episodes ask a noisy posture of the lower body and elbows
      p_random_pose: 0.5
      pose_noise: 0.4
      pose_noise_joints: [hip, knee, ankle, elbow]

networks:
  sigma: 0.05                # training log §6e / §7: the posterior's offset is heard over less noise

policy:
  horizon: 32                # the release's ~1 s (one stride); §32a / §32c: fewer falls, M2 77-78
  state_grad_clip: 0.5       # §8: per-sample clip of the gradient through the rollout states
  average_tau: 0.01          # §20: probes and controller.pt use the weight average
  kl:
    start: 0.00025
    end: 0.0025

objective:
  terms:
    vel: {weight: 3.0, form: averaged}
    pose: {weight: 0.5, form: averaged}    # §28d: 0.05 left the posture goal unheard
    energy: {weight: 0.5, form: step}      # §23-24: the weight that opened the energy channel

curriculum:
  fall_threshold: 1000       # widen every iteration (the shipped walk's setting since §5b)

goals:
  speed: [0, 3.0]
  p_stand: 0.2
  direction_range: 1.5

probe:
  every_minutes: 4
  walk_speed: 1.5
  turn_range: 1.5

logging:
  snapshot_every_minutes: 10
