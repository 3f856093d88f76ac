srp_scene: 1
name: lounge
kind: building
# The familiar building of seed section 5.6.3: a lounge (LR) and two conference rooms
# (CR1, CR2) side by side, 27 m from the lounge along a corridor. Landmarks: a table in
# the lounge with a box on it, a counter by a sink with a box on it, a cabinet; a counter
# in each conference room. Targets follow the hidden distributions of 5.6.3.1:
# pringles always in the cabinet, popcorn always on the table, the coke mostly in the box
# on the table, less often in the box on the counter, rarely on the counter itself
# (a sprite stays in the box on the table), the DVD on either conference-room counter,
# the TV remote mostly on the lounge table, else on a conference-room counter.
rooms:
  - {id: lr, class: Lounge, polygon: [[0, 0], [8, 0], [8, 6], [0, 6]]}
  - {id: corridor, class: Corridor, polygon: [[0, 6], [37, 6], [37, 8], [0, 8]]}
  - {id: cr1, class: ConferenceRoom, polygon: [[25, 0], [31, 0], [31, 6], [25, 6]]}
  - {id: cr2, class: ConferenceRoom, polygon: [[31, 0], [37, 0], [37, 6], [31, 6]]}
walls:
  # lounge (door to the corridor at x 5.0-6.4)
  - {from: [0, 0], to: [8, 0]}
  - {from: [8, 0], to: [8, 6]}
  - {from: [0, 0], to: [0, 8]}
  - {from: [0, 6], to: [5.0, 6]}
  - {from: [6.4, 6], to: [25, 6]}
  # conference rooms (doors at x 27.0-28.4 and 33.0-34.4)
  - {from: [25, 0], to: [37, 0]}
  - {from: [25, 0], to: [25, 6]}
  - {from: [31, 0], to: [31, 6]}
  - {from: [37, 0], to: [37, 8]}
  - {from: [25, 6], to: [27.0, 6]}
  - {from: [28.4, 6], to: [33.0, 6]}
  - {from: [34.4, 6], to: [37, 6]}
  # corridor
  - {from: [0, 8], to: [37, 8]}
robot: {pose: [2.0, 1.5, 0.0]}
objects:
  # landmarks in the lounge
  - {id: table, class: Table, pose: [3.0, 3.0, 0.0, 0.0, 0.0, 0.0]}
  - {id: counter, class: Counter, pose: [6.0, 0.45, 0.0, 0.0, 0.0, 0.0]}
  - {id: sink, class: Sink, pose: [7.3, 0.4, 0.0, 0.0, 0.0, 0.0]}
  - {id: cabinet, class: Cabinet, pose: [0.4, 3.0, 0.0, 0.0, 0.0, 0.0]}
  - {id: box_table, class: Box, on: table, at: [0.3, 0.0]}
  - {id: box_counter, class: Box, on: counter, at: [-0.5, 0.0]}
  # landmarks in the conference rooms
  - {id: counter_cr1, class: Counter, pose: [28.0, 0.45, 0.0, 0.0, 0.0, 0.0]}
  - {id: counter_cr2, class: Counter, pose: [34.0, 0.45, 0.0, 0.0, 0.0, 0.0]}
  # a sprite that keeps company with the coke
  - {id: sprite, class: Sprite, in: box_table}
  # targets: placed by the hidden distributions below
  - {id: pringles, class: Pringles}
  - {id: popcorn, class: Popcorn}
  - {id: coke, class: Coke}
  - {id: dvd, class: DVD}
  - {id: tv_remote, class: TVRemote}
placements:
  pringles:
    - {p: 1.0, in: cabinet}
  popcorn:
    - {p: 1.0, on: table}
  coke:
    - {p: 0.5, in: box_table}
    - {p: 0.1, on: table}
    - {p: 0.3, in: box_counter}
    - {p: 0.1, on: counter}
  dvd:
    - {p: 0.5, on: counter_cr1}
    - {p: 0.5, on: counter_cr2}
  tv_remote:
    - {p: 0.6, on: table}
    - {p: 0.2, on: counter_cr1}
    - {p: 0.2, on: counter_cr2}
