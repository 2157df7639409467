# Two target postures drawn as configs/latent/humanoid_scratch.yaml's collection draws them (the rest pose plus
# N(0, 0.4) on every hip / knee / ankle / elbow joint, clipped to the goal range), for posture_model_check /
# evaluate --postures: the kind of posture the training asks (training log 33a). Reproduced (to 3 decimals) by
#   u = gym.make("FreeMusco/Humanoid-v0").unwrapped; o = u.goal_ranges_obj; rng = np.random.default_rng(0)
#   mask = [any(k in n for k in ("hip", "knee", "ankle", "elbow")) for n in o.pose_joints]
#   twice: np.clip(u.rest_pose + mask * rng.normal(0, 0.4, len(mask)), o.pose_low, o.pose_high), masked joints kept
humanoid:
  noise_0: {ankle_inv_l: 0.017, ankle_inv_r: 0.145, ankle_l: -0.162, ankle_r: -0.127,
    elbow_l: 0.0, elbow_r: 0.426, hip_add_l: 0.379, hip_add_r: -0.053, hip_flex_l: 0.609,
    hip_flex_r: 0.138, hip_rot_l: -0.281, hip_rot_r: 0.256, knee_l: 0.0, knee_r: 0.216}
  noise_1: {ankle_inv_l: 0.086, ankle_inv_r: -0.183, ankle_l: 0.304, ankle_r: -0.281,
    elbow_l: 0.136, elbow_r: 0.867, hip_add_l: -0.404, hip_add_r: 0.361, hip_flex_l: 0.175,
    hip_flex_r: 0.228, hip_rot_l: -0.084, hip_rot_r: 0.038, knee_l: 0.111, knee_r: 0.0}
