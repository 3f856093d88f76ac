srp_scene: 1
name: apartment
kind: building
# The unfamiliar apartment of seed section 5.6.1 (Table 5.1): 10 x 11 m, four rooms,
# six landmarks (counter, table, sofa, coffee table, bed, desk) and three targets
# (coffee machine, laptop, cup), each with two equally likely places. Doors are 1.4 m
# gaps in the walls. The robot starts in the living room.
rooms:
  - {id: kitchen, class: Kitchen, polygon: [[0, 0], [4.5, 0], [4.5, 5], [0, 5]]}
  - {id: living_room, class: LivingRoom, polygon: [[4.5, 0], [10, 0], [10, 6], [4.5, 6]]}
  - {id: bedroom, class: Bedroom, polygon: [[0, 5], [4.5, 5], [4.5, 11], [0, 11]]}
  - {id: office, class: Office, polygon: [[4.5, 6], [10, 6], [10, 11], [4.5, 11]]}
walls:
  # outer walls
  - {from: [0, 0], to: [10, 0]}
  - {from: [10, 0], to: [10, 11]}
  - {from: [10, 11], to: [0, 11]}
  - {from: [0, 11], to: [0, 0]}
  # x = 4.5: kitchen | living room (door y 2.0-3.4), bedroom | office (door y 8.0-9.4)
  - {from: [4.5, 0], to: [4.5, 2.0]}
  - {from: [4.5, 3.4], to: [4.5, 8.0]}
  - {from: [4.5, 9.4], to: [4.5, 11]}
  # y = 5: kitchen | bedroom (door x 1.5-2.9)
  - {from: [0, 5], to: [1.5, 5]}
  - {from: [2.9, 5], to: [4.5, 5]}
  # y = 6: living room | office (door x 6.5-7.9)
  - {from: [4.5, 6], to: [6.5, 6]}
  - {from: [7.9, 6], to: [10, 6]}
robot: {pose: [6.5, 1.5, 1.5707963]}
objects:
  # landmarks
  - {id: counter, class: Counter, pose: [2.0, 0.45, 0.0, 0.0, 0.0, 0.0]}
  - {id: table, class: Table, pose: [2.5, 3.0, 0.0, 0.0, 0.0, 0.0]}
  - {id: sofa, class: Sofa, pose: [7.5, 5.4, 0.0, 0.0, 0.0, 3.1415927]}
  - {id: coffee_table, class: CoffeeTable, pose: [7.5, 4.0, 0.0, 0.0, 0.0, 0.0]}
  - {id: bed, class: Bed, pose: [1.0, 9.8, 0.0, 0.0, 0.0, 1.5707963]}
  - {id: desk, class: Desk, pose: [8.5, 10.4, 0.0, 0.0, 0.0, 0.0]}
  # targets: placed by the hidden distributions below
  - {id: coffee_machine, class: CoffeeMachine}
  - {id: laptop, class: Laptop}
  - {id: cup, class: Cup}
placements:
  coffee_machine:
    - {p: 0.5, on: counter}
    - {p: 0.5, on: table}
  laptop:
    - {p: 0.5, on: desk}
    - {p: 0.5, on: coffee_table}
  cup:
    - {p: 0.5, on: coffee_table}
    - {p: 0.5, on: counter}
