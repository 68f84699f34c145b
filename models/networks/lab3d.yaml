# Laboratory 3D pipe system (paper Sec. VII-A "3D Pipe System Tip Localization", Fig. 8a):
# six straight pipes, 0.2 m long and 5 cm in diameter, joined by five 3D-printed 45 deg
# connectors that turn in different planes, so the centreline is three-dimensional.
# Connectors are modelled as points (nodes C1..C5) where two pipes meet at 45 deg.
# Connector bend radius (estimate, the paper gives none): 0.10 m centreline radius
# (2 D). The paper's device passed all five connectors (Sec. VII-A, Fig. 8a); with the
# robot model's 70 mm x 44 mm rigid segment 2, a bend in a 50 mm pipe must have at
# least 80 mm (docs/planner.md, "Bends with a radius": L^2 / (8 (d - D)) - D / 2),
# more than a long-radius elbow's 1.5 D = 75 mm; a connector printed for the trial is
# drawn with a sweep, so 2 D = 100 mm is taken (a mitred 45 deg corner would not let
# the model's device pass).
# Turn sequence (estimate, the paper gives no drawing with numbers): left, up, right,
# down, left; each turn rotates the heading by 45 deg about an axis perpendicular to it.
# Units: metres, z up (gravity -z). Schema: docs/networks.md.
format: vineplan-network
version: 1
name: lab3d
description: "Laboratory 3D pipe system: six 0.2 m pipes, D = 5 cm, five 45 deg connectors (paper Sec. VII-A, Fig. 8)"
length_unit: m
nodes:
  - id: IN    # entry: the base station feeds the vine in along +x (estimate: frame chosen so)
    position: [0.0, 0.0, 0.0]
    kind: entry
  - id: C1    # 45 deg connector, turn left in the horizontal plane (paper: 45 deg connector; direction estimate)
    position: [0.2, 0.0, 0.0]
    bend_radius: 0.1   # estimate: 2 D sweep of the printed connector (header)
  - id: C2    # 45 deg connector, turn up (paper: 45 deg connector; direction estimate)
    position: [0.3414214, 0.1414214, 0.0]
    bend_radius: 0.1   # estimate: 2 D sweep of the printed connector (header)
  - id: C3    # 45 deg connector, turn right (paper: 45 deg connector; direction estimate)
    position: [0.4414214, 0.2414214, 0.1414214]
    bend_radius: 0.1   # estimate: 2 D sweep of the printed connector (header)
  - id: C4    # 45 deg connector, turn down (paper: 45 deg connector; direction estimate)
    position: [0.612132, 0.212132, 0.2414214]
    bend_radius: 0.1   # estimate: 2 D sweep of the printed connector (header)
  - id: C5    # 45 deg connector, turn left (paper: 45 deg connector; direction estimate)
    position: [0.8025351, 0.179464, 0.1896575]
    bend_radius: 0.1   # estimate: 2 D sweep of the printed connector (header)
  - id: OUT    # open end of the sixth pipe (paper Fig. 8a)
    position: [0.961085, 0.295749, 0.153055]
pipes:
  - id: P1   # straight pipe 1 of 6 (paper Sec. VII-A: 0.2 m long, 5 cm diameter)
    start: IN
    end: C1
    diameter: 0.05
    length: 0.2
  - id: P2   # straight pipe 2 of 6 (paper Sec. VII-A: 0.2 m long, 5 cm diameter)
    start: C1
    end: C2
    diameter: 0.05
    length: 0.2
  - id: P3   # straight pipe 3 of 6 (paper Sec. VII-A: 0.2 m long, 5 cm diameter)
    start: C2
    end: C3
    diameter: 0.05
    length: 0.2
  - id: P4   # straight pipe 4 of 6 (paper Sec. VII-A: 0.2 m long, 5 cm diameter)
    start: C3
    end: C4
    diameter: 0.05
    length: 0.2
  - id: P5   # straight pipe 5 of 6 (paper Sec. VII-A: 0.2 m long, 5 cm diameter)
    start: C4
    end: C5
    diameter: 0.05
    length: 0.2
  - id: P6   # straight pipe 6 of 6 (paper Sec. VII-A: 0.2 m long, 5 cm diameter)
    start: C5
    end: OUT
    diameter: 0.05
    length: 0.2
