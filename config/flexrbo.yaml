# Parameters of the flexrbo_ros node suite (ROS 2 parameter file). Every value here is
# the node's built-in default: edit a copy to change the suite.
#
#   ros2 launch flexrbo_ros flexrbo.launch.py config:=/path/to/flexrbo.yaml workers:=2
#   ros2 run flexrbo_ros reliability_node --ros-args --params-file config/flexrbo.yaml
#   flexrbo up --config config/flexrbo.yaml
#
# The section /flexrbo/reliability applies to every reliability worker (reliability_1,
# reliability_2, ...): the launch file and `flexrbo up` pass it to each. Units are SI.
#
# Read-only (set at start, from this file or -p; `ros2 param set` is refused):
#   simulator: dt, update_rate, frame_id, marker_points_per_element, model_file, model_overrides
#   reliability: max_samples, max_designs, max_total_samples, max_concurrent, model_threads,
#     model_file, model_overrides
#   optimiser: the headless ones (problem ... no_plots), output_root, server_namespace,
#     service_type, model_file, model_overrides

# Model parameters shared by every node (they must agree, or the optimiser's limits and
# the servers' answers describe different manipulators).
/**:
  ros__parameters:
    model_file: ""          # YAML of model parameters, as --params of the in-process commands
    # model_overrides: ["manoeuvre.angle=0.8"]   # group.name=value, as --set (string array)

/flexrbo/simulator:
  ros__parameters:
    real_time_factor: 1.0   # simulated seconds per wall-clock second
    update_rate: 50.0       # [Hz] timer that catches the simulation up with the wall clock
    dt: 0.001               # [s] integration step (implicit midpoint)
    publish_every: 10       # publish tip_state/joint_states every this many steps (100 Hz)
    repeat: true            # repeat the manoeuvre (an echo shows the vibration at once)
    random_parameters: false  # draw E, rho, m_p (or the KL fields) for each run
    seed: 0                 # run k draws from numpy default_rng([seed, k])
    uncertainty: lumped     # lumped | field
    torque_timeout: 0.5     # [s] a torque_command stays applied this long
    max_torque_command: 10.0  # [N m] torque commands are clipped to +- this
    design.hub_inertia: 2.0e-5  # [kg m^2] I_m1 of the simulated link
    design.thickness: 0.002     # [m] h
    design.width: 0.028         # [m] b
    frame_id: base_link
    marker_deflection_scale: 1.0  # display magnification of the deflection in link_marker
    marker_points_per_element: 8

/flexrbo/reliability:
  ros__parameters:
    method: form            # default reliability method: form | mcs | lhs | is
    samples: 0              # default samples of mcs/lhs/is (0: 15000 mcs/lhs, 2000 is)
    seed: 0                 # default seed of the reliability samples
    fidelity: linear        # linear | nonlinear
    uncertainty: lumped     # lumped | field
    sigma_samples: 100      # n_s of sigma_omega1
    sigma_seed: 0
    max_samples: 200000     # per design; larger requests are refused (read-only, as the next two)
    max_designs: 5000       # per EvaluateDesigns request
    max_total_samples: 5000000  # designs x samples (model runs) per request; a nonlinear run counts 500 (10,000 nonlinear runs, about 3 min)
    max_concurrent: 2       # evaluations computed at the same time
    model_threads: 1        # threads of a large model call (workers share the cores)

/flexrbo/optimiser:
  ros__parameters:
    output_root: results    # results of goals that name no output_dir: output_root/<problem>
    chunks: 0               # chunks per generation (0: the servers found when a run starts)
    call_timeout: 120.0     # [s] hard limit of one EvaluateDesigns call
    discovery_timeout: 30.0 # [s] waiting for a reliability server
    max_attempts: 4         # failed attempts of one chunk before the run fails
    straggler_slack: 3.0    # a call slower than slack x the median time per design ...
    straggler_min_wait: 2.0 # ... plus this [s] gets a backup call on an idle server
    service_type: flexrbo_interfaces/srv/EvaluateDesigns  # the reliability servers are found by this type
    server_namespace: ""    # ... in this namespace (empty: the optimiser's own; "/": the whole graph)
    # headless: set problem to run it once, write the results and exit
    problem: ""
    min_reliability: 0.0
    population: 45
    generations: 100
    seed: 1
    method: form
    samples: 0
    reliability_seed: 0
    uncertainty: lumped
    fidelity: linear
    crossover_prob: 0.8
    output_dir: ""
    resume: false
    no_plots: false
