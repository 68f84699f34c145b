# Burrow-like tortuous channel (paper Sec. VII-D "Tiger Salamander Burrow Investigation",
# Fig. 11): a channel about 5 cm across whose reconstructed centreline runs from the mouth
# to a dead end displaced -0.425 m in x, 0.797 m in y and +0.073 m in z (against
# gravity), a continuous bend of 62.0 deg in the x-y plane.
# Shape (estimate): a circular arc in plan of radius 0.8769 m turning 62 deg to the left
# (heading 87.07 deg -> 149.07 deg from +x), drawn as the arc's tangent polygon with 36
# vertices, each turning the heading by 62/36 deg, so the first and last segments lie
# along the arc's end tangents; z rises 0.073 m with a gentle 12 mm undulation on top.
# The diameter varies along the channel (the paper notes varying diameters): 5.5, 5.0
# and 4.8 cm, estimates around "about 5 cm".
# Wall friction 0.4: estimate for LDPE on packed soil (rougher than the lab pipes).
# Units: metres, z up (gravity -z).
format: vineplan-network
version: 1
name: burrow
description: "Burrow-like tortuous channel, about 5 cm across, 62 deg continuous bend (paper Sec. VII-D, Fig. 11)"
length_unit: m
nodes:
  - id: ENTRY   # burrow mouth, origin of the paper's reconstruction (Fig. 11b)
    position: [0.0, 0.0, 0.0]
    kind: entry
  - id: K1   # change of channel diameter (estimate: the burrow's diameter varies, Sec. VII-D)
    position: [-0.0365123, 0.2993991, 0.0341951]
  - id: K2   # change of channel diameter (estimate)
    position: [-0.1803569, 0.5791985, 0.037823]
  - id: DEAD_END   # dead end: displacement (-0.425, 0.797, 0.073) m from the mouth (paper Sec. VII-D)
    position: [-0.425, 0.797, 0.073]
pipes:
  - id: B1   # channel section 1 of 3 (shape estimate, see header); diameter 5.5 cm (estimate)
    start: ENTRY
    end: K1
    diameter: 0.055
    friction: 0.4
    vertices:
      - [0.000674, 0.0131623, 0.0020598]
      - [0.0012301, 0.0395156, 0.0061475]
      - [0.000994, 0.0658736, 0.0101409]
      - [-0.0000341, 0.0922127, 0.0139801]
      - [-0.0018534, 0.1185089, 0.0176103]
      - [-0.0044621, 0.1447386, 0.0209826]
      - [-0.007858, 0.1708781, 0.0240562]
      - [-0.012038, 0.1969037, 0.0267994]
      - [-0.0169982, 0.2227919, 0.0291904]
      - [-0.0227343, 0.2485193, 0.0312182]
      - [-0.0292409, 0.2740627, 0.0328828]
  - id: B2   # channel section 2 of 3 (shape estimate, see header); diameter 5.0 cm (estimate)
    start: K1
    end: K2
    diameter: 0.05
    friction: 0.4
    vertices:
      - [-0.0445419, 0.3245054, 0.035177]
      - [-0.0533224, 0.3493591, 0.0358603]
      - [-0.0628458, 0.3739377, 0.0362857]
      - [-0.0731037, 0.3982189, 0.036502]
      - [-0.0840866, 0.4221809, 0.0365642]
      - [-0.0957848, 0.445802, 0.036532]
      - [-0.1081876, 0.4690609, 0.036468]
      - [-0.1212837, 0.4919365, 0.0364358]
      - [-0.1350615, 0.5144081, 0.036498]
      - [-0.1495084, 0.5364556, 0.0367143]
      - [-0.1646114, 0.5580589, 0.0371397]
  - id: B3   # channel section 3 of 3 (shape estimate, see header); diameter 4.8 cm (estimate)
    start: K2
    end: DEAD_END
    diameter: 0.048
    friction: 0.4
    vertices:
      - [-0.1967305, 0.5998554, 0.0388049]
      - [-0.2137176, 0.6200108, 0.0401172]
      - [-0.2313028, 0.6396466, 0.0417818]
      - [-0.2494701, 0.6587451, 0.0438096]
      - [-0.2682033, 0.6772889, 0.0462006]
      - [-0.2874852, 0.6952613, 0.0489438]
      - [-0.3072986, 0.7126461, 0.0520174]
      - [-0.3276256, 0.7294276, 0.0553897]
      - [-0.3484477, 0.7455906, 0.0590199]
      - [-0.3697462, 0.7611205, 0.0628591]
      - [-0.3915017, 0.7760034, 0.0668525]
      - [-0.4136948, 0.7902256, 0.0709402]
