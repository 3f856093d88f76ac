srp_scene: 1
name: tray_goal_dinner
kind: tabletop
# dinner tray: a plate with a fork on one side and a knife on the other
# The Fetch stands at the origin facing +x; the table (long side across) is 0.85 m ahead
# with its top at 0.74 m; the tray sits on its near half. Offsets ('at') are in the
# supporter's frame: on the table and the tray +x runs along world +y (to the robot's
# left) and +y towards the robot.
robot: {pose: [0.0, 0.0, 0.0]}
objects:
  - {id: table, class: Table, pose: [0.85, 0.0, 0.0, 0.0, 0.0, 1.5707963]}
  - {id: tray, class: Tray, on: table, at: [0.0, 0.22]}
  - {id: plate, class: Plate, on: tray, at: [0.0, 0.0]}
  - {id: fork, class: Fork, on: tray, at: [0.0, 0.085]}
  - {id: knife, class: Knife, on: tray, at: [0.0, -0.085]}
