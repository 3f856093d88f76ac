srp_scene: 1
name: tray_goal_snack
kind: tabletop
# snack tray: a coke next to a sprite, pringles at the other end
# The Fetch stands at the origin facing +x; the table (long side across) is 0.85 m ahead
# with its top at 0.74 m; the tray sits on its near half. Offsets ('at') are in the
# supporter's frame: on the table and the tray +x runs along world +y (to the robot's
# left) and +y towards the robot.
robot: {pose: [0.0, 0.0, 0.0]}
objects:
  - {id: table, class: Table, pose: [0.85, 0.0, 0.0, 0.0, 0.0, 1.5707963]}
  - {id: tray, class: Tray, on: table, at: [0.0, 0.22]}
  - {id: coke, class: Coke, on: tray, at: [-0.15, 0.03]}
  - {id: sprite, class: Sprite, on: tray, at: [-0.07, 0.03]}
  - {id: pringles, class: Pringles, on: tray, at: [0.14, 0.0]}
