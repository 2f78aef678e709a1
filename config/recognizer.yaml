# Parameters of `ros2 run desk_ros recognizer --ros-args --params-file config/recognizer.yaml`.
# Every value shown is the default; `model` defaults to the shipped YuMi model.
# (ro): read-only, fixed at start; (rw): can be set at run time (`ros2 param set`). `recognizer --help` says more.
/**:                             # any node name, any namespace: applies under -r __ns:=/robot1 too
  ros__parameters:
    # model: /path/to/online_model.json   (a manifest; its .onnx.gz lies beside it)
    window_seconds: 0.0          # (ro) 0: the model's window; any other value must equal it
    decode: true                 # (ro) task-decoded labels on ~/surgeme when the model has a task model
    lag: 1.0                     # (ro) s the confirmed labels on ~/surgeme_confirmed wait (needs decoding); 0: off
    segments_from: causal        # (ro) labels ~/segment_events follow: causal (at once) or confirmed (lag s later, surer boundaries)
    trigger: reference           # (ro) 'reference': classify at every left-arm pose; 'rate': the newest window at rate_hz (each window once)
    rate_hz: 30.0                # (rw)
    staleness_limit: 0.5         # (rw) s; an input whose newest sample is older stops the labels
    max_rate_hz: 1000.0          # (ro) highest input rate the ring buffers are sized for
    diagnostics_period: 1.0      # (rw) s between /diagnostics messages; warnings are about this period
    input_depth: 50              # (ro) queue depth of the four sensor-data subscriptions (bursts beyond it are lost: lost_* in diagnostics)
    reorder_allowance: 0.005     # (ro) seconds within which the four inputs are taken in stamp order, not DDS arrival order
    # Where the inputs are and how the grippers read: a model trained from a lab's bags carries
    # them (its manifest's `inputs`) and they are the defaults; otherwise the values below.
    # Set one here only to override the model's.
    # gripper_closed: 0.0        # (rw) position[0] of a closed gripper (dVRK jaw: about 0.0 rad)
    # gripper_open: 1.0          # (rw) position[0] of an open gripper (dVRK jaw: about 1.0 rad)
    # topics (ro), relative: resolved in the node's namespace; remap them instead
    # left_pose_topic: desk/left/pose
    # right_pose_topic: desk/right/pose
    # left_gripper_topic: desk/left/gripper
    # right_gripper_topic: desk/right/gripper
    hardware_id: ''              # (ro) the robot, for /diagnostics ('' = the node's namespace, or 'none')
