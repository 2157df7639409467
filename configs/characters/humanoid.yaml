# Humanoid: ~1.73 m, 75 kg, pelvis ~0.96 m; 12 bodies, 25 joint DoF + free root, 72 muscles.
# Frames: x forward, y left, z up; at zero joint angles every body frame has world orientation.
# Right side is written once (mirror: true makes the _l twin).  Right-side medial = +y.
# Joint sign conventions: positive = flexion (hip, knee, elbow, shoulder, trunk), adduction (hip),
# internal rotation (hip, shoulder), dorsiflexion / inversion (ankle), abduction (shoulder),
# right lateral bending / left rotation (lumbar).
# Segment masses and peak forces follow the reference notes (docs: /work/shared/README.md).
name: humanoid
description: Muscle-actuated human, 72 via-point muscles (22 per leg, 8 trunk, 10 per arm).
root_height: 0.9569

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
    mass: 9.3
    joints:
      - {name: hip_flex_r, axis: [0, -1, 0], range: [-30, 120], damping: 2.0}
      - {name: hip_add_r, axis: [1, 0, 0], range: [-45, 30], damping: 2.0}
      - {name: hip_rot_r, axis: [0, 0, 1], range: [-45, 45], damping: 2.0}
    geoms:
      - {type: capsule, fromto: [0, 0, -0.03, 0, 0, -0.39], size: [0.065]}

  - name: shank_r
    parent: thigh_r
    mirror: true
    pos: [0.0, 0.0, -0.42]
    mass: 3.7
    joints:
      - {name: knee_r, axis: [0, 1, 0], range: [0, 140], damping: 2.0}
    geoms:
      - {type: capsule, fromto: [0, 0, -0.03, 0, 0, -0.37], size: [0.045]}

  - name: foot_r
    parent: shank_r
    mirror: true
    pos: [0.0, 0.0, -0.41]
    mass: 1.6
    joints:
      - {name: ankle_r, axis: [0, -1, 0], range: [-45, 30], damping: 1.0}
      - {name: ankle_inv_r, axis: [1, 0, 0], range: [-20, 30], damping: 1.0}

  - name: torso
    parent: pelvis
    pos: [0.0, 0.0, 0.10]
    mass: 26.6
    joints:
      - {name: lumbar_flex, axis: [0, 1, 0], range: [-30, 70], damping: 5.0, stiffness: 30.0}
      - {name: lumbar_bend, axis: [1, 0, 0], range: [-30, 30], damping: 5.0, stiffness: 30.0}
      - {name: lumbar_rot, axis: [0, 0, 1], range: [-30, 30], damping: 5.0, stiffness: 30.0}
    geoms:
      - {type: capsule, fromto: [0, 0, 0.04, 0, 0, 0.34], size: [0.13]}
      - {type: capsule, fromto: [0, -0.15, 0.38, 0, 0.15, 0.38], size: [0.055]}
      - {type: capsule, fromto: [0, 0, 0.40, 0, 0, 0.48], size: [0.05]}
      - {type: sphere, pos: [0.01, 0, 0.57], size: [0.10]}

  - name: upper_arm_r
    parent: torso
    mirror: true
    pos: [0.0, -0.19, 0.38]
    mass: 2.0
    joints:
      - {name: shoulder_flex_r, axis: [0, -1, 0], range: [-60, 170], damping: 1.0}
      - {name: shoulder_abd_r, axis: [-1, 0, 0], range: [-30, 160], damping: 1.0}
      - {name: shoulder_rot_r, axis: [0, 0, 1], range: [-80, 80], damping: 1.0}
    geoms:
      - {type: capsule, fromto: [0, 0, -0.02, 0, 0, -0.26], size: [0.04]}

  - name: forearm_r
    parent: upper_arm_r
    mirror: true
    pos: [0.0, 0.0, -0.29]
    mass: 1.7        # forearm 1.2 + hand 0.5
    joints:
      - {name: elbow_r, axis: [0, -1, 0], range: [0, 150], damping: 0.5}
    geoms:
      - {type: capsule, fromto: [0, 0, -0.02, 0, 0, -0.24], size: [0.032]}
      - {type: sphere, pos: [0, 0, -0.30], size: [0.042]}      # hand

end_effectors:
  - {name: foot_r, bone: foot_r, kind: foot, mirror: true,
     geom: {type: box, pos: [0.065, 0, -0.045], size: [0.12, 0.045, 0.025]}}

rest_pose:
  hip_flex_r: 5
  knee_r: 10
  ankle_r: 5
  shoulder_abd_r: 8
  elbow_r: 15

muscles:
  # ---------------------------------------------------------------- leg (per side)
  - name: iliopsoas_r
    mirror: true
    force: 2000
    path:
      - {bone: pelvis, pos: [0.0, -0.04, 0.08]}
      - {bone: pelvis, pos: [0.05, -0.075, -0.05]}
      - {bone: thigh_r, pos: [0.01, 0.015, -0.06]}
  - name: rect_fem_r
    mirror: true
    force: 1200
    path:
      - {bone: pelvis, pos: [0.045, -0.09, -0.02]}
      - {bone: thigh_r, pos: [0.045, 0.0, -0.36]}
      - {bone: shank_r, pos: [0.06, 0.0, 0.03]}        # patella (moves with the tibia)
      - {bone: shank_r, pos: [0.04, 0.0, -0.07]}
  - name: vas_lat_r
    mirror: true
    force: 2500
    path:
      - {bone: thigh_r, pos: [0.02, -0.03, -0.12]}
      - {bone: shank_r, pos: [0.06, -0.01, 0.03]}
      - {bone: shank_r, pos: [0.04, 0.0, -0.07]}
  - name: vas_med_r
    mirror: true
    force: 2500
    path:
      - {bone: thigh_r, pos: [0.02, 0.02, -0.15]}
      - {bone: shank_r, pos: [0.06, 0.01, 0.03]}
      - {bone: shank_r, pos: [0.04, 0.0, -0.07]}
  - name: semimem_r
    mirror: true
    force: 2500
    path:
      - {bone: pelvis, pos: [-0.05, -0.07, -0.11]}
      - {bone: shank_r, pos: [-0.035, 0.025, -0.06]}
  - name: bifem_lh_r
    mirror: true
    force: 2700
    path:
      - {bone: pelvis, pos: [-0.055, -0.075, -0.10]}
      - {bone: shank_r, pos: [-0.03, -0.04, -0.05]}
  - name: bifem_sh_r
    mirror: true
    force: 800
    path:
      - {bone: thigh_r, pos: [-0.01, -0.025, -0.22]}
      - {bone: shank_r, pos: [-0.03, -0.04, -0.05]}
  - name: glut_max_sup_r
    mirror: true
    force: 1000
    path:
      - {bone: pelvis, pos: [-0.11, -0.05, 0.06]}
      - {bone: pelvis, pos: [-0.09, -0.12, -0.04]}
      - {bone: thigh_r, pos: [-0.01, -0.06, -0.08]}
  - name: glut_max_inf_r
    mirror: true
    force: 1000
    path:
      - {bone: pelvis, pos: [-0.12, -0.03, -0.02]}
      - {bone: pelvis, pos: [-0.09, -0.10, -0.10]}
      - {bone: thigh_r, pos: [-0.02, -0.04, -0.12]}
  - name: glut_med_ant_r
    mirror: true
    force: 1000
    path:
      - {bone: pelvis, pos: [0.03, -0.13, 0.06]}
      - {bone: thigh_r, pos: [0.01, -0.07, -0.03]}
  - name: glut_med_post_r
    mirror: true
    force: 1000
    path:
      - {bone: pelvis, pos: [-0.05, -0.12, 0.06]}
      - {bone: thigh_r, pos: [-0.01, -0.07, -0.03]}
  - name: add_mag_r
    mirror: true
    force: 2300
    path:
      - {bone: pelvis, pos: [-0.03, -0.03, -0.11]}
      - {bone: thigh_r, pos: [-0.01, 0.02, -0.30]}
  - name: add_long_r
    mirror: true
    force: 800
    path:
      - {bone: pelvis, pos: [0.04, -0.03, -0.09]}
      - {bone: thigh_r, pos: [0.0, 0.015, -0.20]}
  - name: hip_ext_rot_r          # piriformis / obturators / quadratus femoris
    mirror: true
    force: 500
    path:
      - {bone: pelvis, pos: [-0.09, -0.03, -0.02]}
      - {bone: thigh_r, pos: [-0.02, -0.055, 0.0]}
  - name: tfl_r                  # tensor fasciae latae: internal rotation, abduction, flexion
    mirror: true
    force: 400
    path:
      - {bone: pelvis, pos: [0.06, -0.12, 0.03]}
      - {bone: thigh_r, pos: [0.03, -0.06, -0.12]}
  - name: gastroc_med_r
    mirror: true
    force: 1250
    path:
      - {bone: thigh_r, pos: [-0.02, 0.025, -0.40]}
      - {bone: shank_r, pos: [-0.045, 0.02, -0.12]}
      - {bone: foot_r, pos: [-0.05, 0.0, -0.02]}
  - name: gastroc_lat_r
    mirror: true
    force: 1250
    path:
      - {bone: thigh_r, pos: [-0.02, -0.025, -0.40]}
      - {bone: shank_r, pos: [-0.045, -0.02, -0.12]}
      - {bone: foot_r, pos: [-0.05, 0.0, -0.02]}
  - name: soleus_r
    mirror: true
    force: 4000
    path:
      - {bone: shank_r, pos: [-0.025, 0.0, -0.15]}
      - {bone: foot_r, pos: [-0.05, 0.0, -0.02]}
  - name: tib_ant_r
    mirror: true
    force: 3000
    path:
      - {bone: shank_r, pos: [0.025, -0.015, -0.12]}
      - {bone: shank_r, pos: [0.035, 0.005, -0.37]}    # extensor retinaculum
      - {bone: foot_r, pos: [0.11, 0.025, -0.035]}
  - name: tib_post_r
    mirror: true
    force: 3600
    path:
      - {bone: shank_r, pos: [-0.01, 0.005, -0.15]}
      - {bone: shank_r, pos: [-0.03, 0.025, -0.41]}    # behind the medial malleolus
      - {bone: foot_r, pos: [0.03, 0.03, -0.05]}
  - name: peroneus_r
    mirror: true
    force: 950
    path:
      - {bone: shank_r, pos: [-0.005, -0.04, -0.15]}
      - {bone: shank_r, pos: [-0.03, -0.04, -0.41]}    # behind the lateral malleolus
      - {bone: foot_r, pos: [0.06, -0.04, -0.05]}
  - name: ext_dig_r
    mirror: true
    force: 600
    path:
      - {bone: shank_r, pos: [0.02, -0.025, -0.12]}
      - {bone: shank_r, pos: [0.035, -0.015, -0.37]}
      - {bone: foot_r, pos: [0.15, -0.02, -0.035]}
  # ---------------------------------------------------------------- trunk
  - name: erector_r
    mirror: true
    force: 2500
    path:
      - {bone: pelvis, pos: [-0.09, -0.04, 0.06]}
      - {bone: torso, pos: [-0.11, -0.045, 0.12]}
      - {bone: torso, pos: [-0.10, -0.05, 0.32]}
  - name: rect_abd_r
    mirror: true
    force: 600
    path:
      - {bone: pelvis, pos: [0.09, -0.03, -0.04]}
      - {bone: torso, pos: [0.12, -0.04, 0.05]}
      - {bone: torso, pos: [0.11, -0.05, 0.28]}
  - name: ext_obl_r              # contralateral trunk rotation
    mirror: true
    force: 900
    path:
      - {bone: pelvis, pos: [0.10, 0.01, -0.02]}
      - {bone: torso, pos: [0.05, -0.13, 0.22]}
  - name: int_obl_r              # ipsilateral trunk rotation
    mirror: true
    force: 900
    path:
      - {bone: pelvis, pos: [0.0, -0.13, 0.05]}
      - {bone: torso, pos: [0.11, 0.03, 0.20]}
  # ---------------------------------------------------------------- arm (per side)
  - name: delt_ant_r
    mirror: true
    force: 500
    path:
      - {bone: torso, pos: [0.05, -0.15, 0.42]}
      - {bone: upper_arm_r, pos: [0.025, -0.01, -0.12]}
  - name: delt_mid_r             # shoulder abductor
    mirror: true
    force: 700
    path:
      - {bone: torso, pos: [0.0, -0.215, 0.43]}
      - {bone: upper_arm_r, pos: [0.0, -0.045, -0.01]}
      - {bone: upper_arm_r, pos: [0.0, -0.035, -0.11]}
  - name: delt_post_r
    mirror: true
    force: 500
    path:
      - {bone: torso, pos: [-0.06, -0.17, 0.42]}
      - {bone: upper_arm_r, pos: [-0.025, -0.01, -0.12]}
  - name: pect_r
    mirror: true
    force: 1000
    path:
      - {bone: torso, pos: [0.12, -0.05, 0.28]}
      - {bone: upper_arm_r, pos: [0.025, 0.01, -0.06]}
  - name: lat_r
    mirror: true
    force: 900
    path:
      - {bone: torso, pos: [-0.11, -0.06, 0.10]}
      - {bone: torso, pos: [-0.08, -0.15, 0.28]}
      - {bone: upper_arm_r, pos: [-0.005, 0.015, -0.06]}
  - name: biceps_r
    mirror: true
    force: 600
    path:
      - {bone: torso, pos: [0.03, -0.18, 0.40]}
      - {bone: upper_arm_r, pos: [0.035, 0.0, -0.14]}
      - {bone: forearm_r, pos: [0.025, 0.0, -0.04]}
  - name: brachialis_r
    mirror: true
    force: 900
    path:
      - {bone: upper_arm_r, pos: [0.02, 0.0, -0.15]}
      - {bone: forearm_r, pos: [0.02, 0.0, -0.035]}
  - name: triceps_r
    mirror: true
    force: 800
    path:
      - {bone: torso, pos: [-0.015, -0.18, 0.35]}
      - {bone: upper_arm_r, pos: [-0.035, 0.0, -0.20]}
      - {bone: forearm_r, pos: [-0.025, 0.0, 0.025]}
  - name: infraspin_r            # external rotator
    mirror: true
    force: 800
    path:
      - {bone: torso, pos: [-0.09, -0.12, 0.36]}
      - {bone: upper_arm_r, pos: [-0.02, -0.025, 0.0]}
  - name: subscap_r              # internal rotator
    mirror: true
    force: 800
    path:
      - {bone: torso, pos: [-0.06, -0.10, 0.35]}
      - {bone: torso, pos: [0.02, -0.15, 0.37]}
      - {bone: upper_arm_r, pos: [0.025, 0.01, -0.01]}
