# Parameters of spring_balance_node, every one at its default (ROS 2 parameter file format).
#
#   spring_balance_node --ros-args --params-file config/params.yaml
#   ros2 launch spring_balance_ros spring_balance.launch.py params_file:=/path/to/params.yaml
#
# Copy it, change what you need, delete the rest. "/**" matches the node under any name and
# namespace. The lines "# name: value" are parameters too, left commented on purpose: the launch
# file sets config_file and use_sim_time from its arguments (a params_file would override them),
# and payload.* default to the config file's payload. Uncomment one to set it here.
# test/test_params_file.py checks that this file lists every parameter the node declares, each
# with the value the node uses when it is not set.
/**:
  ros__parameters:
    # -- model --------------------------------------------------------------------------------
    # The balance config (robot, workspace, payload, springs); empty: the package's default.yaml.
    # Read only.
    # config_file: ''
    # URDF text, used when the config has no robot.urdf; empty: take the robot_description
    # topic (transient local).
    robot_description: ''
    # Link carrying the payload; empty: no payload. Default: the config's payload.link.
    # payload.link: link4
    # Payload mass in kg (finite, >= 0). Default: the config's. Changes the model at run time.
    # payload.mass: 0.0
    # Payload centre of mass [x, y, z] in m in the payload link frame. Default: the config's.
    # payload.com: [0.15, 0.0, 0.0]
    # Re-tune the springs (as ~/retune does) whenever a payload.* parameter changes.
    auto_retune: false
    # Largest residual (N m, N for prismatic joints) a re-tune must reach to succeed
    # (0 to 1e6); 0: none, a re-tune succeeds when it lowers the residual.
    retune.tolerance: 0.0
    # Joints held at a fixed value where joint_states omit them, as "name=value" entries
    # (rad or m), e.g. ['panda_finger_joint1=0.0']; [''] (or only empty entries): the config's
    # robot.hold. Read only.
    hold_joints: ['']

    # -- input --------------------------------------------------------------------------------
    # Evaluate and publish for every Nth complete joint state (1 to 100000; 1: every message).
    evaluate_every: 1
    # joint_states messages with more names or positions are dropped (1 to 1000000).
    joint_states.max_entries: 512
    # The joint_states subscription's QoS (read at start; the topic as the node resolves it).
    qos_overrides:
      /joint_states:
        subscription:
          depth: 100
          history: keep_last
          reliability: best_effort

    # -- /diagnostics -------------------------------------------------------------------------
    # Seconds between two reports (0.01 to 3600). Read only.
    diagnostics.period: 1.0
    # Seconds without joint_states after which the status is STALE (0.001 to 3600).
    diagnostics.stale_timeout: 1.0
    # WARN / ERROR when abs(residual) of a joint exceeds this fraction of its URDF effort limit.
    diagnostics.residual_warn_fraction: 0.05
    diagnostics.residual_error_fraction: 0.2
    # Absolute thresholds in N m (N for prismatic joints): one value for all joints or one per
    # model joint; a value > 0 replaces the fraction-based threshold, 0 keeps it.
    diagnostics.residual_warn: [0.0]
    diagnostics.residual_error: [0.0]
    # WARN when the estimated share of joint_states lost in a report period exceeds this (0-1).
    diagnostics.loss_warn_fraction: 0.01

    # -- ~/effort_command (gravity feed-forward for ros2_control) -------------------------------
    # Publish ~/effort_command (std_msgs/Float64MultiArray, the residual torque). Read only.
    effort_command.enabled: false
    # Its joint order (the controller's joints); [''] (or only empty names): model order.
    # A joint the model does not have gets 0. Read only.
    effort_command.joints: ['']
    # When no joint state was evaluated for stale_timeout s, and at shutdown: zero (one zero
    # command, then nothing until fresh input) or hold (keep the last command).
    effort_command.on_stale: zero
    # Seconds without an evaluated joint state after which ~/effort_command is stale.
    stale_timeout: 0.5

    # -- outputs --------------------------------------------------------------------------------
    # Most messages per second on the torque, efficiency and system efficiency topics (the
    # newest evaluation; 0 to 100000); 0: every evaluation. ~/effort_command is not decimated.
    monitor_rate_hz: 0.0
    # ~/springs (visualization_msgs/MarkerArray) per second, from the latest evaluated joint
    # state (0 to 1000); 0: off. Read only.
    markers_rate_hz: 10.0

    # -- the model check (joint_states that carry effort) ---------------------------------------
    # WARN when the 1 s RMS of measured - expected effort of a joint exceeds this (N m): one
    # value or one per model joint; 0: 3 % of the joint's URDF effort limit (1 N m without one).
    discrepancy.warn: [0.0]
    # Identify the mass and centre of mass of a payload on payload.link from the efforts.
    payload_estimation.enabled: false
    # Let the model's payload follow a confident estimate (then auto_retune re-tunes).
    payload_estimation.apply: false
    # An estimate is applied (or WARNed about) only when it differs by more than this (kg).
    payload_estimation.min_change: 0.1
    # Estimate each spring's stiffness scale k_estimated / k_config.
    spring_estimation.enabled: false
    # WARN when a stiffness scale is off 1 by more than this fraction (0 to 10).
    spring_estimation.warn_fraction: 0.1

    # -- rclpy's own --------------------------------------------------------------------------
    # Use /clock (the launch file sets it from its use_sim_time argument).
    # use_sim_time: false
    # Serve ~/get_type_description (rclpy's default). Read only.
    start_type_description_service: true
