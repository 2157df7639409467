# Chimanoid: chimpanzee-like humanoid, 68 kg, pelvis ~0.68 m; 12 bodies, 25 joint DoF + free
# root, 72 muscles.  Derived from humanoid.yaml (same topology, joint conventions, attachment
# layout): leg lengths x0.7 (thigh 6.5 kg, shank 2.6 kg), arm lengths x1.2 (upper arm 2.4 kg,
# forearm 1.4 + hand 0.5 kg), arm muscle forces x2.5 (chimpanzee arms bear weight), leg and trunk
# forces unchanged.  Hands are contact end effectors (kind: hand) for quadrupedal gaits; the rest
# pose stands on the feet, slightly crouched.  See the humanoid file for sign conventions.
name: chimanoid
description: 'Chimpanzee-like humanoid: the humanoid topology with leg lengths x0.7, arm lengths x1.2, arm muscles x2.5, hands as contact end effectors; 72 muscles.'
root_height: 0.6812
joint_defaults: {damping: 1.0, armature: 0.02, stiffness: 0.0}
muscle_defaults: {timeconst: [0.01, 0.04]}

bones:
  - name: pelvis
    parent: null
    mass: 11.8
    geoms:
      - {type: capsule, fromto: [-0.01, -0.075, 0.0, -0.01, 0.075, 0.0], size: [0.09]}
  - name: thigh_r
    parent: pelvis
    mirror: true
    pos: [0.0, -0.085, -0.06]
    mass: 6.5
    joints:
      - {name: hip_flex_r, axis: [0, -1, 0], range: [-30, 120], damping: 2.0}
      - {name: hip_add_r, axis: [1, 0, 0], range: [-45, 30], damping: 2.0}
      - {name: hip_rot_r, axis: [0, 0, 1], range: [-45, 45], damping: 2.0}
    geoms:
      - {type: capsule, fromto: [0.0, 0.0, -0.021, 0.0, 0.0, -0.273], size: [0.065]}
  - name: shank_r
    parent: thigh_r
    mirror: true
    pos: [0.0, 0.0, -0.294]
    mass: 2.6
    joints:
      - {name: knee_r, axis: [0, 1, 0], range: [0, 140], damping: 2.0}
    geoms:
      - {type: capsule, fromto: [0.0, 0.0, -0.021, 0.0, 0.0, -0.259], size: [0.045]}
  - name: foot_r
    parent: shank_r
    mirror: true
    pos: [0.0, 0.0, -0.287]
    mass: 1.4
    joints:
      - {name: ankle_r, axis: [0, -1, 0], range: [-45, 30], damping: 1.0}
      - {name: ankle_inv_r, axis: [1, 0, 0], range: [-20, 30], damping: 1.0}
  - name: torso
    parent: pelvis
    pos: [0.0, 0.0, 0.1]
    mass: 26.6
    joints:
      - {name: lumbar_flex, axis: [0, 1, 0], range: [-30, 70], damping: 5.0, stiffness: 30.0}
      - {name: lumbar_bend, axis: [1, 0, 0], range: [-30, 30], damping: 5.0, stiffness: 30.0}
      - {name: lumbar_rot, axis: [0, 0, 1], range: [-30, 30], damping: 5.0, stiffness: 30.0}
    geoms:
      - {type: capsule, fromto: [0, 0, 0.04, 0, 0, 0.34], size: [0.13]}
      - {type: capsule, fromto: [0, -0.15, 0.38, 0, 0.15, 0.38], size: [0.055]}
      - {type: capsule, fromto: [0, 0, 0.4, 0, 0, 0.48], size: [0.05]}
      - {type: sphere, pos: [0.01, 0, 0.57], size: [0.1]}
  - name: upper_arm_r
    parent: torso
    mirror: true
    pos: [0.0, -0.19, 0.38]
    mass: 2.4
    joints:
      - {name: shoulder_flex_r, axis: [0, -1, 0], range: [-60, 170], damping: 1.0}
      - {name: shoulder_abd_r, axis: [-1, 0, 0], range: [-30, 160], damping: 1.0}
      - {name: shoulder_rot_r, axis: [0, 0, 1], range: [-80, 80], damping: 1.0}
    geoms:
      - {type: capsule, fromto: [0.0, 0.0, -0.024, 0.0, 0.0, -0.312], size: [0.04]}
  - name: forearm_r
    parent: upper_arm_r
    mirror: true
    pos: [0.0, 0.0, -0.348]
    mass: 1.9
    joints:
      - {name: elbow_r, axis: [0, -1, 0], range: [0, 150], damping: 0.5}
    geoms:
      - {type: capsule, fromto: [0.0, 0.0, -0.024, 0.0, 0.0, -0.288], size: [0.032]}

end_effectors:
  - name: foot_r
    bone: foot_r
    kind: foot
    mirror: true
    geom: {type: box, pos: [0.065, 0.0, -0.0315], size: [0.12, 0.045, 0.0175]}
  - name: hand_r
    bone: forearm_r
    kind: hand
    mirror: true
    geom: {type: sphere, pos: [0.0, 0.0, -0.36], size: [0.045]}

rest_pose:
  hip_flex_r: 10
  knee_r: 20
  ankle_r: 10
  lumbar_flex: 8
  shoulder_flex_r: 5
  shoulder_abd_r: 8
  elbow_r: 20

muscles:
  - name: iliopsoas_r
    mirror: true
    force: 2000
    path:
      - {bone: pelvis, pos: [0.0, -0.04, 0.08]}
      - {bone: pelvis, pos: [0.05, -0.075, -0.05]}
      - {bone: thigh_r, pos: [0.01, 0.015, -0.042]}
  - name: rect_fem_r
    mirror: true
    force: 1200
    path:
      - {bone: pelvis, pos: [0.045, -0.09, -0.02]}
      - {bone: thigh_r, pos: [0.045, 0.0, -0.252]}
      - {bone: shank_r, pos: [0.06, 0.0, 0.021]}
      - {bone: shank_r, pos: [0.04, 0.0, -0.049]}
  - name: vas_lat_r
    mirror: true
    force: 2500
    path:
      - {bone: thigh_r, pos: [0.02, -0.03, -0.084]}
      - {bone: shank_r, pos: [0.06, -0.01, 0.021]}
      - {bone: shank_r, pos: [0.04, 0.0, -0.049]}
  - name: vas_med_r
    mirror: true
    force: 2500
    path:
      - {bone: thigh_r, pos: [0.02, 0.02, -0.105]}
      - {bone: shank_r, pos: [0.06, 0.01, 0.021]}
      - {bone: shank_r, pos: [0.04, 0.0, -0.049]}
  - name: semimem_r
    mirror: true
    force: 2500
    path:
      - {bone: pelvis, pos: [-0.05, -0.07, -0.11]}
      - {bone: shank_r, pos: [-0.035, 0.025, -0.042]}
  - name: bifem_lh_r
    mirror: true
    force: 2700
    path:
      - {bone: pelvis, pos: [-0.055, -0.075, -0.1]}
      - {bone: shank_r, pos: [-0.03, -0.04, -0.035]}
  - name: bifem_sh_r
    mirror: true
    force: 800
    path:
      - {bone: thigh_r, pos: [-0.01, -0.025, -0.154]}
      - {bone: shank_r, pos: [-0.03, -0.04, -0.035]}
  - name: glut_max_sup_r
    mirror: true
    force: 1000
    path:
      - {bone: pelvis, pos: [-0.11, -0.05, 0.06]}
      - {bone: pelvis, pos: [-0.09, -0.12, -0.04]}
      - {bone: thigh_r, pos: [-0.01, -0.06, -0.056]}
  - name: glut_max_inf_r
    mirror: true
    force: 1000
    path:
      - {bone: pelvis, pos: [-0.12, -0.03, -0.02]}
      - {bone: pelvis, pos: [-0.09, -0.1, -0.1]}
      - {bone: thigh_r, pos: [-0.02, -0.04, -0.084]}
  - name: glut_med_ant_r
    mirror: true
    force: 1000
    path:
      - {bone: pelvis, pos: [0.03, -0.13, 0.06]}
      - {bone: thigh_r, pos: [0.01, -0.07, -0.021]}
  - name: glut_med_post_r
    mirror: true
    force: 1000
    path:
      - {bone: pelvis, pos: [-0.05, -0.12, 0.06]}
      - {bone: thigh_r, pos: [-0.01, -0.07, -0.021]}
  - name: add_mag_r
    mirror: true
    force: 2300
    path:
      - {bone: pelvis, pos: [-0.03, -0.03, -0.11]}
      - {bone: thigh_r, pos: [-0.01, 0.02, -0.21]}
  - name: add_long_r
    mirror: true
    force: 800
    path:
      - {bone: pelvis, pos: [0.04, -0.03, -0.09]}
      - {bone: thigh_r, pos: [0.0, 0.015, -0.14]}
  - name: hip_ext_rot_r
    mirror: true
    force: 500
    path:
      - {bone: pelvis, pos: [-0.09, -0.03, -0.02]}
      - {bone: thigh_r, pos: [-0.02, -0.055, 0.0]}
  - name: tfl_r
    mirror: true
    force: 400
    path:
      - {bone: pelvis, pos: [0.06, -0.12, 0.03]}
      - {bone: thigh_r, pos: [0.03, -0.06, -0.084]}
  - name: gastroc_med_r
    mirror: true
    force: 1250
    path:
      - {bone: thigh_r, pos: [-0.02, 0.025, -0.28]}
      - {bone: shank_r, pos: [-0.045, 0.02, -0.084]}
      - {bone: foot_r, pos: [-0.05, 0.0, -0.014]}
  - name: gastroc_lat_r
    mirror: true
    force: 1250
    path:
      - {bone: thigh_r, pos: [-0.02, -0.025, -0.28]}
      - {bone: shank_r, pos: [-0.045, -0.02, -0.084]}
      - {bone: foot_r, pos: [-0.05, 0.0, -0.014]}
  - name: soleus_r
    mirror: true
    force: 4000
    path:
      - {bone: shank_r, pos: [-0.025, 0.0, -0.105]}
      - {bone: foot_r, pos: [-0.05, 0.0, -0.014]}
  - name: tib_ant_r
    mirror: true
    force: 3000
    path:
      - {bone: shank_r, pos: [0.025, -0.015, -0.084]}
      - {bone: shank_r, pos: [0.035, 0.005, -0.259]}
      - {bone: foot_r, pos: [0.11, 0.025, -0.0245]}
  - name: tib_post_r
    mirror: true
    force: 3600
    path:
      - {bone: shank_r, pos: [-0.01, 0.005, -0.105]}
      - {bone: shank_r, pos: [-0.03, 0.025, -0.287]}
      - {bone: foot_r, pos: [0.03, 0.03, -0.035]}
  - name: peroneus_r
    mirror: true
    force: 950
    path:
      - {bone: shank_r, pos: [-0.005, -0.04, -0.105]}
      - {bone: shank_r, pos: [-0.03, -0.04, -0.287]}
      - {bone: foot_r, pos: [0.06, -0.04, -0.035]}
  - name: ext_dig_r
    mirror: true
    force: 600
    path:
      - {bone: shank_r, pos: [0.02, -0.025, -0.084]}
      - {bone: shank_r, pos: [0.035, -0.015, -0.259]}
      - {bone: foot_r, pos: [0.15, -0.02, -0.0245]}
  - name: erector_r
    mirror: true
    force: 2500
    path:
      - {bone: pelvis, pos: [-0.09, -0.04, 0.06]}
      - {bone: torso, pos: [-0.11, -0.045, 0.12]}
      - {bone: torso, pos: [-0.1, -0.05, 0.32]}
  - name: rect_abd_r
    mirror: true
    force: 600
    path:
      - {bone: pelvis, pos: [0.09, -0.03, -0.04]}
      - {bone: torso, pos: [0.12, -0.04, 0.05]}
      - {bone: torso, pos: [0.11, -0.05, 0.28]}
  - name: ext_obl_r
    mirror: true
    force: 900
    path:
      - {bone: pelvis, pos: [0.1, 0.01, -0.02]}
      - {bone: torso, pos: [0.05, -0.13, 0.22]}
  - name: int_obl_r
    mirror: true
    force: 900
    path:
      - {bone: pelvis, pos: [0.0, -0.13, 0.05]}
      - {bone: torso, pos: [0.11, 0.03, 0.2]}
  - name: delt_ant_r
    mirror: true
    force: 1250
    path:
      - {bone: torso, pos: [0.05, -0.15, 0.42]}
      - {bone: upper_arm_r, pos: [0.025, -0.01, -0.144]}
  - name: delt_mid_r
    mirror: true
    force: 1750
    path:
      - {bone: torso, pos: [0.0, -0.215, 0.43]}
      - {bone: upper_arm_r, pos: [0.0, -0.045, -0.012]}
      - {bone: upper_arm_r, pos: [0.0, -0.035, -0.132]}
  - name: delt_post_r
    mirror: true
    force: 1250
    path:
      - {bone: torso, pos: [-0.06, -0.17, 0.42]}
      - {bone: upper_arm_r, pos: [-0.025, -0.01, -0.144]}
  - name: pect_r
    mirror: true
    force: 2500
    path:
      - {bone: torso, pos: [0.12, -0.05, 0.28]}
      - {bone: upper_arm_r, pos: [0.025, 0.01, -0.072]}
  - name: lat_r
    mirror: true
    force: 2250
    path:
      - {bone: torso, pos: [-0.11, -0.06, 0.1]}
      - {bone: torso, pos: [-0.08, -0.15, 0.28]}
      - {bone: upper_arm_r, pos: [-0.005, 0.015, -0.072]}
  - name: biceps_r
    mirror: true
    force: 1500
    path:
      - {bone: torso, pos: [0.03, -0.18, 0.4]}
      - {bone: upper_arm_r, pos: [0.035, 0.0, -0.168]}
      - {bone: forearm_r, pos: [0.025, 0.0, -0.048]}
  - name: brachialis_r
    mirror: true
    force: 2250
    path:
      - {bone: upper_arm_r, pos: [0.02, 0.0, -0.18]}
      - {bone: forearm_r, pos: [0.02, 0.0, -0.042]}
  - name: triceps_r
    mirror: true
    force: 2000
    path:
      - {bone: torso, pos: [-0.015, -0.18, 0.35]}
      - {bone: upper_arm_r, pos: [-0.035, 0.0, -0.24]}
      - {bone: forearm_r, pos: [-0.025, 0.0, 0.03]}
  - name: infraspin_r
    mirror: true
    force: 2000
    path:
      - {bone: torso, pos: [-0.09, -0.12, 0.36]}
      - {bone: upper_arm_r, pos: [-0.02, -0.025, 0.0]}
  - name: subscap_r
    mirror: true
    force: 2000
    path:
      - {bone: torso, pos: [-0.06, -0.1, 0.35]}
      - {bone: torso, pos: [0.02, -0.15, 0.37]}
      - {bone: upper_arm_r, pos: [0.025, 0.01, -0.012]}
