# Parameters of the flexrbo_ros node suite (ROS 2 parameter file). Every value here is
# the node's built-in default: edit a copy to change the suite.
#
#   ros2 launch flexrbo_ros flexrbo.launch.py config:=/path/to/flexrbo.yaml workers:=2
#   ros2 run flexrbo_ros reliability_node --ros-args --params-file config/flexrbo.yaml
#   flexrbo up --config config/flexrbo.yaml
#
# The section /flexrbo/reliability applies to every reliability worker (reliability_1,
# reliability_2, ...): the launch file and `flexrbo up` pass it to each. Units are SI.
# Parameters marked read-only are set at start (from this file or -p); `ros2 param set`
# refuses them.
#
# Generated from flexrbo_ros/service/declarations.py (the one declaration of every
# parameter): python -m flexrbo_ros.service.declarations > config/flexrbo.yaml

# Model parameters shared by every node (they must agree, or the optimiser's limits and
# the servers' answers describe different manipulators).
/**:
  ros__parameters:
    model_file: ""  # YAML file of model parameters (as --params of the in-process commands); empty: the defaults; read-only
    # model_overrides: ["manoeuvre.angle=0.8"]  # model parameter overrides group.name=value (as --set); read-only

/flexrbo/simulator:
  ros__parameters:
    real_time_factor: 1.0  # simulated seconds per wall-clock second; in [0.001, 100]
    update_rate: 50.0  # timer rate at which the simulation catches up with the wall clock [Hz]; in [1, 1000]; read-only
    dt: 0.001  # integration step (rounded so that whole steps fill a run) [s]; in [1e-05, 0.01]; read-only
    publish_every: 10  # publish a sample every this many steps; in [1, 1e+06]
    repeat: true  # start the next run of the manoeuvre when one ends
    random_parameters: false  # draw the uncertain inputs at random for each run (seeded)
    seed: 0  # seed of the per-run draws (run k uses [seed, k]); >= 0
    uncertainty: lumped  # model of the drawn inputs: lumped or field; one of lumped, field
    torque_timeout: 0.5  # simulation time a torque command stays applied [s]; in [0, 3600]
    max_torque_command: 10.0  # torque commands are clipped to +- this (the default manoeuvre's peak torque is about 1 N m) [N m]; in [1e-09, 1e+06]
    design.hub_inertia: 2.0e-05  # I_m1 of the simulated link (applies from the next run) [kg m^2]; in [1e-09, 100]
    design.thickness: 0.002  # h (applies from the next run) [m]; in [1e-06, 1]
    design.width: 0.028  # b (applies from the next run) [m]; in [1e-06, 1]
    frame_id: base_link  # base frame of tip_position and link_marker; read-only
    marker_deflection_scale: 1.0  # display magnification of the deflection in link_marker; in [0, 10000]
    marker_points_per_element: 8  # points per finite element in link_marker; in [1, 100]; read-only

/flexrbo/reliability:
  ros__parameters:
    method: form  # default reliability method of requests that name none; one of form, mcs, lhs, is; read-only
    samples: 0  # default samples per design of mcs/lhs/is (0: the library's, 15000 for mcs/lhs, 2000 for is); in [0, 1e+09]; read-only
    seed: 0  # default seed of the reliability samples; >= 0; read-only
    fidelity: linear  # default model of the limit state: linear or nonlinear; one of linear, nonlinear; read-only
    uncertainty: lumped  # default uncertainty model: lumped or field; one of lumped, field; read-only
    sigma_samples: 100  # default n_s, samples of sigma_omega1; in [2, 1e+09]; read-only
    sigma_seed: 0  # default seed of the sigma_omega1 samples; >= 0; read-only
    max_samples: 200000  # most samples per design a request may ask for; >= 2; read-only
    max_designs: 5000  # most designs in one EvaluateDesigns request; >= 1; read-only
    max_total_samples: 5000000  # most designs x samples (model runs) in one request; a nonlinear run counts 500 linear ones, a FORM analysis 50 runs; >= 2; read-only
    max_request_seconds: 60.0  # longest predicted computation of one request (from this node's model cost, measured at start-up); longer ones are refused, with the estimate [s]; in [0.1, 86400]; read-only
    max_concurrent: 2  # evaluations computed at the same time (threads); more requests wait, refusals never do; in [1, 64]; read-only
    model_threads: 1  # threads of each large model call of this process (1: several workers share the cores; raise it for a lone worker); in [1, 256]; read-only

/flexrbo/optimiser:
  ros__parameters:
    problem: ""  # headless: Table 3 problem: I-a, I-b, I-c (GA), II-d, II-e, II-f, III-g, III-h (NSGA-II); read-only
    min_reliability: 0.0  # headless: reliability bound R(l) of types I and III; in [0, 1]; read-only
    population: 45  # headless: population size (the paper's 45); 0 = the default; in [4, 100000]; read-only
    generations: 100  # headless: generations, the initial population counting as the first (the paper's 100); with resume: the checkpoint's own; 0 = the default; in [1, 1e+06]; read-only
    seed: 1  # headless: seed of the optimiser's random generator; -1 = the default; >= 0; read-only
    method: form  # headless: reliability method: form (improved HL-RF), mcs (plain Monte Carlo), lhs (Latin hypercube, the paper's MCS), is (importance sampling at the FORM design point); '' = the default; one of form, mcs, lhs, is; read-only
    fidelity: linear  # headless: model of the limit state: linear (the linearised model solved exactly by modal superposition) or nonlinear (Eq. 9 integrated, implicit midpoint); '' = the default; one of linear, nonlinear; read-only
    output_dir: ""  # headless: folder of the result files, inside the optimiser's results root (output_root; a relative one is taken from it; empty: output_root/<problem>); read-only
    resume: false  # headless: continue from the checkpoint in output_dir, if there is one (generations more than the run had extends it); read-only
    samples: 0  # headless: samples per design of the sampling methods (default 15000 for mcs and lhs, 2000 for is); 0 = the default; >= 2; read-only
    reliability_seed: 0  # headless: seed of the reliability samples, common to all designs; -1 = the default; >= 0; read-only
    uncertainty: lumped  # headless: uncertain inputs: lumped E, rho, m_p (D9) or KL random fields of E(x), rho(x) (D10); '' = the default; one of lumped, field; read-only
    crossover_prob: 0.8  # headless: SBX crossover probability (the paper's crossover rate); 0.0 = the default; in [0, 1]; read-only
    no_plots: false  # headless: do not write the PNG plots; read-only
    output_root: results  # results root: the only folder the optimiser writes into (goals' output_dir inside it; a relative root is the node's working directory's); read-only
    chunks: 0  # chunks per generation (0: the servers found when a run starts); fixed for a run; in [0, 10000]
    call_timeout: 120.0  # hard limit of one EvaluateDesigns call [s]; in [0.1, 86400]
    discovery_timeout: 30.0  # waiting for a reliability server [s]; in [0.1, 86400]
    max_attempts: 4  # failed attempts of one chunk before the run fails; in [1, 100]
    straggler_slack: 3.0  # a call slower than this x the median time per design ...; in [1, 1000]
    straggler_min_wait: 2.0  # ... plus this gets a backup call on an idle server [s]; in [0, 3600]
    service_type: flexrbo_interfaces/srv/EvaluateDesigns  # service type of the reliability servers; read-only
    server_namespace: ""  # namespace of the reliability servers used (empty: this node's own; '/': every server of the graph); read-only
