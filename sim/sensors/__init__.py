"""Sensor noise models of the emulator (seeded, in code: MuJoCo's noise attribute does nothing)."""

from sim.sensors.kinect import KinectDepthModel, KinectNoiseParams

__all__ = ["KinectDepthModel", "KinectNoiseParams"]
