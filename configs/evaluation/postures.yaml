# Runtime target postures for `python -m latent_controller.evaluate --sections posture` (issue 18):
# per character, named conditions, each a set of joint -> target angle (rad); every other joint
# of the goal pose stays at the rest pose. Angles must lie in the env's goal_ranges["pose"].
# The humanoid's and chimanoid's crouches keep the foot flat: ankle = knee - hip, as at rest.
humanoid:
  crouch:            # symmetric lower body
    {hip_flex_r: 0.45, knee_r: 0.9, ankle_r: 0.45, hip_flex_l: 0.45, knee_l: 0.9, ankle_l: 0.45}
  right_leg_bent:    # asymmetric lower body
    {hip_flex_r: 0.45, knee_r: 0.9, ankle_r: 0.45}
  bent_elbows:
    {elbow_r: 1.57, elbow_l: 1.57}
chimanoid:
  crouch:
    {hip_flex_r: 0.6, knee_r: 1.1, ankle_r: 0.5, hip_flex_l: 0.6, knee_l: 1.1, ankle_l: 0.5}
  right_leg_bent:
    {hip_flex_r: 0.6, knee_r: 1.1, ankle_r: 0.5}
  bent_elbows:
    {elbow_r: 1.57, elbow_l: 1.57}
ostrich:
  crouch:
    {knee_r: 0.4, intertarsal_r: 0.8, knee_l: 0.4, intertarsal_l: 0.8}
  right_leg_bent:
    {knee_r: 0.4, intertarsal_r: 0.8}
  neck_down:
    {neck1_pitch: 0.3, neck2_pitch: 0.3, neck3_pitch: 0.3}
