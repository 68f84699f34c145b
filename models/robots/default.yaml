# The externally steered vine robot of Qin, Grinberg, Heap & Okamura,
# "3D Steering and Localization in Pipes and Burrows Using an Externally Steered
# Soft Growing Robot" (../shared/paper/). Every parameter: value, unit, source.
#   source "paper ..."   : printed in the paper (section / figure named)
#   source "derived ..." : computed from paper values (formula given)
#   source "estimate ...": engineering estimate, with the reasoning
# Units are converted to SI on load; see docs/robot_model.md.
name: qin2025-external-steering
description: Externally steered vine robot, 3-DOF tendon-driven tip mount with bracing (paper device)

geometry:
  joint_radius:          # r in the paper: rigid cylinder container radius = tendon offset from the joint axis
    value: 20.0
    unit: mm
    source: "estimate: the device passes 50 mm pipes (Sec. VI-A) and its retracted brace has the segment's outer diameter; 20 mm container radius inside a 44 mm shell"
  joint_half_height:     # h in the paper: half height of the silicone soft joint
    value: 9.863
    unit: mm
    source: "derived: the joint limit is reached when the rigid sections touch (Sec. IV-A, Fig. 4a): q_max = 2 atan(h/r) -> h = r tan(52.5 deg / 2)"
  tip_length:            # L2 in the paper: length of the tip (distal) container
    value: 58.437
    unit: mm
    source: "derived: r_eff = h + L2 + r = 88.3 mm (Sec. VI-A; the paper prints 88.3 cm, but the device fits 5 cm pipes so it is mm)"
  proximal_length:       # rigid segment 2 (motors, brace) between the two soft joints
    value: 70.0
    unit: mm
    source: "estimate: holds three Pololu micro gearmotors, the brace and the MCU (Sec. V-A, Fig. 5)"
  outer_diameter:        # device shell, also the brace's retracted diameter
    value: 44.0
    unit: mm
    source: "estimate: fits the 50 mm lab pipes and the 53 mm maze with clearance (Sec. VI); retracted brace has the segment's diameter (Sec. V-A)"
  joint_limit:           # theta_max = alpha_max, each joint angle
    value: 52.5
    unit: deg
    source: "paper Sec. IV-A: maximum rotation when the two rigid sections intersect, 52.5 deg"
  proximal_joint_limit:  # the passive (proximal) soft joint, same geometry
    value: 52.5
    unit: deg
    source: "paper Sec. IV-A: theta_i,max = 52.5 deg for the soft joints i (same moulded joint)"

actuation:
  spool_radius:          # r_m
    value: 1.75676
    unit: mm
    source: "derived: blocked-force test, tau_m = r_m F_t (Eq. blockedforce): 13.0 N*mm / 7.40 N"
  stall_torque:          # at the spool (after the gearbox)
    value: 13.0
    unit: N*mm
    source: "paper Sec. VI-B: measured at 3.3 V from the blocked-force test; the datasheet value is 3.20 % off"
  blocked_force:         # peak tendon force along z in the blocked-force test
    value: 7.40
    unit: N
    source: "paper Sec. VI-B, Fig. 7: peak 7.40 N along z (0.650 N x, 0.640 N y)"
  gear_ratio:
    value: 700
    unit: "1"
    source: "paper Sec. V-A: Pololu 700:1 plastic planetary gearmotor"
  torque_derating:       # fraction of stall torque the planner may use for holding
    value: 0.8
    unit: "1"
    source: "estimate: the paper saw the blocked force decay over repeated trials (plastic gearbox wear, Sec. VI-B); keep 20 % margin"
  antagonist_pretension: # cap on co-contraction of the right/left pair: F0 F1 <= P^2
    value: 0.1
    unit: N
    source: "estimate: still needed next to min_tension: pulling both side tendons tilts a drooped tip further down (their wound-in length grows with |theta| either way), so without a cap the IK would hold down poses by the pair fighting, which the paper's design leaves to gravity (Sec. V-A); 0.1 N is small against the 7.4 N capacity"
  min_tension:           # holding tension every tendon keeps in every IK solution
    value: 0.02
    unit: N
    source: "estimate: position-controlled spools need every tendon taut (a slack line can jump its 1.76 mm spool or its guide hole, and its spool angle then no longer sets the pose); 0.02 N (the weight of 2 g) is well under the antagonist cap (0.1 N, both of a pair hold it at once) and 0.3 % of the 5.9 N holding limit; kept this small because the up tendon's holding tension, which no down tendon balances, tilts a weightless tip up by min_tension r / k (0.8 deg with the estimated 0.03 N*m/rad stiffness); the paper gives no value"

tip:
  mass:                  # distal rigid section with camera, IMU, wiring
    value: 30.0
    unit: g
    source: "estimate: 3D-printed container (~15 g), BNO055 breakout, Nicla Vision camera, wiring (Sec. V-B)"
  com_distance:          # centre of mass from the distal joint centre, along the tip axis
    value: 39.08
    unit: mm
    source: "estimate: mid-length of the tip container, h + L2/2"
  joint_stiffness:       # rotational stiffness k_theta = k_beta of the silicone joint
    value: 0.03
    unit: N*m/rad
    source: "estimate: Ecoflex 00-50 (Sec. V-A), small-strain Young's modulus E ~ 0.09 MPa (Smooth-On: 100 % modulus 83 kPa); the spherical joint sits inside the three tendons (r = 20 mm) and carries the wiring channels (Sec. V-A), so a hollow silicone core of outer radius ~10.5 mm and bore ~8 mm bending over the joint height 2h = 19.7 mm: k = E I / (2h), I = pi (10.5^4 - 8^4) / 4 mm^4 = 6.3e-9 m^4 -> 0.029 N*m/rad. Bounds from the paper's tests (docs/robot_model.md): above m g c = 0.0115 N*m/rad, else the vertical tip of Sec. VI-A could not be held on its up sweep (no down tendon); below 0.068 N*m/rad, else the stall tension could not hold the cone's edge between two tendons (azimuth 45 deg) on the boundary sweep of Sec. VI-A. 0.03 sits at the geometric mean of the bounds (0.028)"

brace:
  extended_diameter:
    value: 61.0
    unit: mm
    source: "paper Sec. V-A: extended state outside diameter 61 mm"
  roll_stiffness:        # torsional stiffness about the body axis while the brace is retracted (locked when braced)
    value: 0.2
    unit: N*m/rad
    source: "estimate: the mount twists the inflated LDPE body behind it; a 50 mm body of ~50 um LDPE (G ~ 90 MPa) has GJ = 2 pi R^3 t G ~ 0.44 N*m^2/rad, over the ~2 m of body behind the tip that is not held by wall contact that is 0.22 N*m/rad; consistent with the paper steering its 45 deg maze turns unbraced (Sec. VI-C), which the roll tolerance of docs/robot_model.md allows above 0.11 N*m/rad, and with it bracing the vented anti-gravity up steer (Sec. VII-C): vented (statics.VENTED_ROLL_FRACTION, 2 %) the body keeps 4 mN*m/rad, below the 8.1 mN*m/rad the raised 45 deg tip needs, for any value below 0.41 N*m/rad; 0.2 taken"

growth:
  body_diameter:
    value: 50.0
    unit: mm
    source: "paper Sec. VI-A: 5 cm pipes, radius as small as 2.5 cm (abstract)"
  operating_pressure:
    value: 5.5
    unit: kPa
    source: "paper Sec. VI-A/B: constant 5.5 kPa via the QB3 regulator"
  max_pressure:
    value: 15.0
    unit: kPa
    source: "estimate: thin-walled LDPE vine bodies of 5 cm are typically run below ~15 kPa"
  yield_pressure:        # pressure needed to evert with no tail tension
    value: 1.5
    unit: kPa
    source: "estimate: typical eversion threshold of thin LDPE vine bodies"
  tail_base_tension:     # tail tension at the base, before any bend
    value: 0.3
    unit: N
    source: "estimate: spool and feed friction of the base station"
  tail_length:
    value: 5.0
    unit: m
    source: "estimate: laboratory base-station spool; the field burrow trial needed under 1 m"
  wall_friction:         # default tail/body friction coefficient for the capstan model
    value: 0.3
    unit: "1"
    source: "estimate: LDPE on PVC / soil; used where a pipe has no friction of its own"
