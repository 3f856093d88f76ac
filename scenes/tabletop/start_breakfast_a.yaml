srp_scene: 1
name: tray_start_breakfast_a
kind: tabletop
# a start for goal_breakfast: everything beside the tray
# The Fetch stands at the origin facing +x; the table (long side across) is 0.85 m ahead
# with its top at 0.74 m; the tray sits on its near half. Offsets ('at') are in the
# supporter's frame: on the table and the tray +x runs along world +y (to the robot's
# left) and +y towards the robot.
robot: {pose: [0.0, 0.0, 0.0]}
objects:
  - {id: table, class: Table, pose: [0.85, 0.0, 0.0, 0.0, 0.0, 1.5707963]}
  - {id: tray, class: Tray, on: table, at: [0.0, 0.22]}
  - {id: plate, class: Plate, on: table, at: [-0.4, 0.25]}
  - {id: cup, class: Cup, on: table, at: [0.35, 0.3]}
  - {id: bowl, class: Bowl, on: table, at: [0.48, 0.28]}
  - {id: spoon, class: Spoon, on: table, at: [-0.33, 0.36]}
