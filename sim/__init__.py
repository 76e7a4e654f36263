"""The MuJoCo hardware emulator of the binpick work cell (the paper's RX60, JR3, ADIS, gripper, Kinect).

Core, free of transport:
  * :class:`sim.emulator.CellEmulator` -- ``step(Command) -> StepOutput`` per 2 ms control cycle.
  * :mod:`sim.commands` -- JointCommand, GripperCommand, Command, faults.
  * :mod:`sim.outputs` -- StepOutput (sensor samples of one step) and Truth (evaluators only).
  * :mod:`sim.config` -- EmulatorConfig: physics, drives, noise, calibration error (hashable).
  * :mod:`sim.piles`, :mod:`sim.scenarios`, :mod:`sim.scenes` -- seeded piles, named scenarios,
    held-part scenes and the hand-joint excitation.
  * :mod:`sim.realtime` -- wall-clock pacing; :mod:`sim.depth` -- Kinect rendering (sync or threaded).
On top: :mod:`sim.service` (``binpick sim``) and :mod:`sim.messages` (protobuf conversion).
"""
