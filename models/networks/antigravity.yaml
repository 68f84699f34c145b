# Anti-gravity test (paper Sec. VII-C "Pipe Navigation Opposing Gravity", Fig. 10): a
# straight pipe section, D = 5.3 cm, with a branch turning 45 deg upward (against gravity).
# The robot stops with its tip at the branch elbow (node ELBOW), braces, steers up and
# grows into the upward branch. Section lengths: estimate 0.30 m each (from the photo,
# Fig. 10; the paper gives no lengths). Branch bend radius (estimate, the paper gives
# none): 0.08 m centreline radius (1.5 D, as the maze's printed branches; the robot
# model's rigid segment 2 needs >= 46 mm in 53 mm, docs/planner.md "Bends with a
# radius"). Units: metres, z up (gravity -z).
format: vineplan-network
version: 1
name: antigravity
description: "Straight pipe D = 5.3 cm with a 45 deg upward branch (paper Sec. VII-C, Fig. 10)"
length_unit: m
nodes:
  - id: IN      # entry: horizontal feed along +x (frame: estimate)
    position: [0.0, 0.0, 0.0]
    kind: entry
  - id: ELBOW   # branch elbow: the straight section goes on, the branch rises at 45 deg (paper Sec. VII-C)
    position: [0.3, 0.0, 0.0]
    bend_radius: 0.08   # estimate: 1.5 D sweep of the branch (header)
  - id: STRAIGHT_END   # end of the straight section (length estimate 0.30 m)
    position: [0.6, 0.0, 0.0]
  - id: UP_END  # end of the upward branch, 45 deg above horizontal (paper Sec. VII-C; length estimate 0.30 m)
    position: [0.512132, 0.0, 0.212132]
pipes:
  - id: FEED    # straight pipe to the elbow (paper: D = 5.3 cm; length estimate)
    start: IN
    end: ELBOW
    diameter: 0.053
  - id: STRAIGHT  # straight continuation past the elbow (paper: D = 5.3 cm; length estimate)
    start: ELBOW
    end: STRAIGHT_END
    diameter: 0.053
  - id: UP      # 45 deg upward branch, against gravity (paper Sec. VII-C; D = 5.3 cm assumed as the main pipe)
    start: ELBOW
    end: UP_END
    diameter: 0.053
