# 2D branching maze (paper Sec. VII-B "2D Pipe Branching System Steering", Fig. 9): seven
# 3D-printed branching pieces, each offering two directions, straight on (passive) or a
# 45 deg right turn; every junction is connected by a straight pipe 15.0 cm long with
# 5.30 cm inner diameter. The maze lies flat on the table (z = 0).
# Layout (estimate; the paper shows a photo, no drawing): the pieces J1..J7 form one
# chain from the entry IN to the goal GOAL. At each piece the chain leaves either
# straight on or right, and the other outlet is a 15.0 cm dead-end pipe to an end point
# X1..X7. Route to the goal: J1 straight, J2 right, J3 straight, J4 right, J5 straight,
# J6 straight, J7 right (four right turns of 45 deg in all, as the robot made in Fig. 9).
# Branch bend radius (estimate, the paper gives none): each piece's 45 deg right outlet
# sweeps with a centreline radius of 0.08 m (1.5 D, a long-radius elbow's proportion,
# ASME B16.9). The robot took four such turns (Fig. 9); the robot model's rigid
# segment 2 needs at least 46 mm in a 53 mm pipe (docs/planner.md, "Bends with a
# radius"), so the estimate is not what lets it pass by a hair; a sharp (mitred)
# branch would not let the model's device pass.
# Units: metres, z up (gravity -z). Schema: docs/networks.md.
format: vineplan-network
version: 1
name: maze2d
description: "2D branching maze: seven junctions, each straight on or 45 deg right, 15.0 cm pipes, 5.30 cm inner diameter (paper Sec. VII-B, Fig. 9)"
length_unit: m
nodes:
  - id: IN     # entry: the vine enters along +x (frame: estimate)
    position: [0.0, 0.0, 0.0]
    kind: entry
  - id: J1     # branching piece 1 of 7: straight on or 45 deg right (paper Sec. VII-B)
    position: [0.15, 0.0, 0.0]
    bend_radius: 0.08   # estimate: 1.5 D sweep of the printed branch (header)
  - id: J2     # branching piece 2 of 7: straight on or 45 deg right (paper Sec. VII-B)
    position: [0.3, 0.0, 0.0]
    bend_radius: 0.08   # estimate: 1.5 D sweep of the printed branch (header)
  - id: J3     # branching piece 3 of 7: straight on or 45 deg right (paper Sec. VII-B)
    position: [0.406066, -0.106066, 0.0]
    bend_radius: 0.08   # estimate: 1.5 D sweep of the printed branch (header)
  - id: J4     # branching piece 4 of 7: straight on or 45 deg right (paper Sec. VII-B)
    position: [0.512132, -0.212132, 0.0]
    bend_radius: 0.08   # estimate: 1.5 D sweep of the printed branch (header)
  - id: J5     # branching piece 5 of 7: straight on or 45 deg right (paper Sec. VII-B)
    position: [0.512132, -0.362132, 0.0]
    bend_radius: 0.08   # estimate: 1.5 D sweep of the printed branch (header)
  - id: J6     # branching piece 6 of 7: straight on or 45 deg right (paper Sec. VII-B)
    position: [0.512132, -0.512132, 0.0]
    bend_radius: 0.08   # estimate: 1.5 D sweep of the printed branch (header)
  - id: J7     # branching piece 7 of 7: straight on or 45 deg right (paper Sec. VII-B)
    position: [0.512132, -0.662132, 0.0]
    bend_radius: 0.08   # estimate: 1.5 D sweep of the printed branch (header)
  - id: GOAL   # end of the chain after J7's right outlet (layout estimate)
    position: [0.406066, -0.7681981, 0.0]
  - id: X1     # dead end on J1's right outlet (layout estimate)
    position: [0.256066, -0.106066, 0.0]
  - id: X2     # dead end on J2's straight-on outlet (layout estimate)
    position: [0.45, 0.0, 0.0]
  - id: X3     # dead end on J3's right outlet (layout estimate)
    position: [0.406066, -0.256066, 0.0]
  - id: X4     # dead end on J4's straight-on outlet (layout estimate)
    position: [0.6181981, -0.3181981, 0.0]
  - id: X5     # dead end on J5's right outlet (layout estimate)
    position: [0.406066, -0.4681981, 0.0]
  - id: X6     # dead end on J6's right outlet (layout estimate)
    position: [0.406066, -0.6181981, 0.0]
  - id: X7     # dead end on J7's straight-on outlet (layout estimate)
    position: [0.512132, -0.812132, 0.0]
pipes:
  - id: M1     # chain pipe IN -> J1 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: IN
    end: J1
    diameter: 0.053
    length: 0.15
  - id: M2     # chain pipe J1 -> J2 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J1
    end: J2
    diameter: 0.053
    length: 0.15
  - id: M3     # chain pipe J2 -> J3 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J2
    end: J3
    diameter: 0.053
    length: 0.15
  - id: M4     # chain pipe J3 -> J4 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J3
    end: J4
    diameter: 0.053
    length: 0.15
  - id: M5     # chain pipe J4 -> J5 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J4
    end: J5
    diameter: 0.053
    length: 0.15
  - id: M6     # chain pipe J5 -> J6 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J5
    end: J6
    diameter: 0.053
    length: 0.15
  - id: M7     # chain pipe J6 -> J7 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J6
    end: J7
    diameter: 0.053
    length: 0.15
  - id: M8     # chain pipe J7 -> GOAL (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J7
    end: GOAL
    diameter: 0.053
    length: 0.15
  - id: S1     # dead-end pipe at J1 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J1
    end: X1
    diameter: 0.053
    length: 0.15
  - id: S2     # dead-end pipe at J2 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J2
    end: X2
    diameter: 0.053
    length: 0.15
  - id: S3     # dead-end pipe at J3 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J3
    end: X3
    diameter: 0.053
    length: 0.15
  - id: S4     # dead-end pipe at J4 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J4
    end: X4
    diameter: 0.053
    length: 0.15
  - id: S5     # dead-end pipe at J5 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J5
    end: X5
    diameter: 0.053
    length: 0.15
  - id: S6     # dead-end pipe at J6 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J6
    end: X6
    diameter: 0.053
    length: 0.15
  - id: S7     # dead-end pipe at J7 (paper Sec. VII-B: straight pipe 15.0 cm, inner diameter 5.30 cm)
    start: J7
    end: X7
    diameter: 0.053
    length: 0.15
