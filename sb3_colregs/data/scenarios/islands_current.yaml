# Two islands, a uniform set plus one vortex, and targets with three behaviours.
name: islands-current
area: [0, 10000, 0, 10000]
resolution: 25.0
time_limit: 3600.0
current:
  uniform_kn: [0.5, 0.2]          # [north, east]
  vortices:
    - {north: 6500, east: 6500, circulation: 1500.0, core_radius: 400.0}   # Γ in m²/s
islands:
  - vertices: [[3000, 3500], [3300, 4400], [3900, 4600], [4300, 4000], [4000, 3300], [3400, 3100]]
  - vertices: [[6000, 2000], [6400, 2600], [7000, 2400], [6800, 1700]]
own_ship:
  vessel_class: viknes830
  start: [1000, 2000]
  heading_deg: 40.0
  speed_kn: 9.0
  goal: [8800, 8000]
targets:
  - name: ferry
    north: 8000
    east: 2000
    course_deg: 120.0
    speed_kn: 10.0
    behaviour: waypoints
    waypoints: [[5500, 5500], [3000, 8500]]
  - name: fisher
    north: 5000
    east: 8500
    course_deg: 250.0
    speed_kn: 5.0
    behaviour: erratic
  - name: yacht
    north: 9000
    east: 6000
    course_deg: 200.0
    speed_mps: 3.0
    behaviour: give_way
