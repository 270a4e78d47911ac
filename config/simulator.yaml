# Parameters of the simulator node (`rotor-sim simulator --params-file config/simulator.yaml`).
# ROS 2 params format; `/**` matches the node under any name and namespace. SI units except
# where a name says otherwise (km/h). Parameters marked [live] can be changed while running
# (parameter service; a rejected value gives the reason and the run goes on as it was).
/**:
  ros__parameters:
    # Sensor namespace: the topics are <namespace>/accel, .../accel/info, ... (read by the
    # command, not a ROS parameter; --namespace overrides it).
    namespace: axle_box_left
    config: ""                 # transmission params YAML ("" = config/transmission.yaml)
    scenario: healthy          # name in config/scenarios/ or a YAML path
    seed: -1                   # random seed: noise, track, jitter (-1 = the scenario's)
    speed_kmh: -1.0            # [live] constant train speed, km/h (-1 = the scenario's)
    # speed_profile: [0.0, 60.0, 10.0, 120.0]  # [live] pairs [t s, speed km/h], t from when
    #                                           # it is set; setting speed_kmh ends it
    samples_per_msg: 1024      # samples per accel message (1024 at 25.6 kHz = 40 ms)
    real_time: true            # pace to the node clock (wall, or /clock with use_sim_time)
    max_speedup: 0.0           # real_time false: x wall clock, 0 = as fast as possible;
                               #   /clock is published and stamps are simulated time
                               #   (the first table at settle_s)
    settle_s: 1.0              # start-up transient simulated but not published, s
    duration_s: 0.0            # stop after this much simulated time, s (0 = run until stopped)
    frame_id: ""               # sensor frame ("" = the scenario's sensor.frame_id)
    status_period_s: 1.0       # health report on /diagnostics every this many s
    max_lag_s: 0.5             # lag behind the clock beyond which the health is ERROR, s
    wait_for_subscribers: 0    # publish once accel, joint_states and once_per_rev have this
                               #   many subscribers each (rotor-sim up: diagnostics + recorder)
    wait_timeout_s: 30.0       # start anyway after this long without them, s
    # [live] fault sizes, m: 0 removes the fault, -1 keeps the scenario's. A fault the
    # scenario lacks is added on the sensor's bearing / the gear mesh / the first wheel.
    faults.outer_race.width: -1.0        # spall width B (seed: 1 mm), 1e-6 to 0.05
    faults.inner_race.width: -1.0        # spall width B, 1e-6 to 0.05
    faults.rolling_element.width: -1.0   # pit width on one roller, 1e-6 to 0.05
    faults.root_crack.length: -1.0       # crack length q (seed: 0.5-2 mm), 1e-5 to 0.05
    faults.tooth_wear.length: -1.0       # flank spall extent along the profile, 1e-5 to 0.1
    faults.wheel_polygon.amplitude: -1.0 # largest polygon radius amplitude, 0 to 5e-3
    faults.wheel_flat.length: -1.0       # flat length, 1e-3 to 0.2
