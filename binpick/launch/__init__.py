"""The launcher: start a deployment's services, keep them alive, stop them in order."""
from binpick.launch.deployment import Deployment, RouterSpec, ServiceSpec, ShutdownSpec, ZenohArgs, load_deployment, parse_deployment
from binpick.launch.errors import DeploymentError, LaunchError
from binpick.launch.launcher import LaunchEvent, Launcher, State, new_run_dir
from binpick.launch.restart_policy import RestartPolicy

__all__ = [
    "Deployment", "DeploymentError", "LaunchError", "LaunchEvent", "Launcher", "RestartPolicy", "RouterSpec",
    "ServiceSpec", "ShutdownSpec", "State", "ZenohArgs", "load_deployment", "new_run_dir", "parse_deployment",
]
