"""Where the package's binaries are, for the scripts: an explicit directory (--bin or
$GRANULAR_LANGEVIN_BIN), else the catkin workspaces of the sourced ROS environment (any
workspace the package was built in), else the repository's own .catkin_ws."""
import os
import shutil
import subprocess

PACKAGE = "granular_langevin"
SCRIPTS = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))  # the scripts, as run or installed


def _package_root():
    """The package's directory: the repository the scripts sit in, else (scripts installed by
    catkin_install_python) the package's share directory, as rospack finds it."""
    here = os.path.dirname(SCRIPTS)
    if os.path.isdir(os.path.join(here, "config", "scenes")):
        return here
    try:
        import rospkg
        return rospkg.RosPack().get_path(PACKAGE)
    except Exception:  # no ROS environment: the paths below name what is missing
        return here


REPO = _package_root()


def find_tool(name, bin_dir=None):
    """The path of the package's executable `name`; raises FileNotFoundError saying what to do."""
    bin_dir = bin_dir or os.environ.get("GRANULAR_LANGEVIN_BIN")
    if bin_dir:
        path = os.path.join(bin_dir, name)
        if os.access(path, os.X_OK):
            return path
        raise FileNotFoundError("%s: not an executable (from --bin / GRANULAR_LANGEVIN_BIN)" % path)
    try:  # catkin's own lookup, as rosrun does it
        from catkin.find_in_workspaces import find_in_workspaces
        found = find_in_workspaces(["libexec"], project=PACKAGE, path=name, first_match_only=True)
        if found:
            return found[0]
    except ImportError:  # a Python without ROS's modules: ask the command instead
        if shutil.which("catkin_find"):
            r = subprocess.run(["catkin_find", "--first-only", "--libexec", PACKAGE, name],
                               stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
            if r.returncode == 0 and r.stdout.strip():
                return r.stdout.strip().splitlines()[0]
    path = os.path.join(REPO, ".catkin_ws", "devel", "lib", PACKAGE, name)
    if os.access(path, os.X_OK):
        return path
    raise FileNotFoundError("%s not found: source the setup.bash of a catkin workspace where %s is built, "
                            "or pass --bin DIR (or set GRANULAR_LANGEVIN_BIN)" % (name, PACKAGE))


def default_store():
    """Run store of scripts/reproduce: beside the repository's own build, else under $ROS_HOME."""
    if os.path.isdir(os.path.join(REPO, ".catkin_ws")):
        return os.path.join(REPO, ".catkin_ws", "reproduce")
    return os.path.join(os.environ.get("ROS_HOME", os.path.expanduser("~/.ros")), PACKAGE, "reproduce")
