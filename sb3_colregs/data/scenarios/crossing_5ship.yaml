# The paper's 5-ship crossing without jitter, hand-computed (equals generate("crossing", rng, jitter=False, variant="simultaneous")).
# Own ship northbound at 5 m/s from (1000, 5000) to (9000, 5000); mid-route time T_mid = 800 s.
# Each target is back-propagated from its CPA: p0 = d_cpa * n - v_rel * t_cpa.
name: crossing
area: [0, 10000, 0, 10000]
resolution: 25.0
time_limit: 3200.0
own_ship:
  vessel_class: viknes830
  start: [1000, 5000]
  heading_deg: 0.0
  speed_mps: 5.0
  goal: [9000, 5000]
targets:
  - name: head_on        # Rule 14: v_rel (-10, 0), t_CPA 640 s, DCPA 0 -> (1000 + 6400, 5000)
    north: 7400
    east: 5000
    course_deg: 180.0
    speed_mps: 5.0
  - name: starboard      # Rule 15/16 give-way: v_rel (-5, -4.5), t_CPA 720 s -> (1000 + 3600, 5000 + 3240)
    north: 4600
    east: 8240
    course_deg: 270.0
    speed_mps: 4.5
  - name: port           # Rule 15/17 stand-on: v_rel (-5, 4.5), t_CPA 800 s -> (1000 + 4000, 5000 - 3600)
    north: 5000
    east: 1400
    course_deg: 90.0
    speed_mps: 4.5
  - name: overtaken      # Rule 13 (own ship overtakes): v_rel (-3, 0), t_CPA 880 s, DCPA 100 m to port
    north: 3640
    east: 4900
    course_deg: 0.0
    speed_mps: 2.0
