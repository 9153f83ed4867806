"""What the rostests share around a roslaunch they start themselves."""
import signal
import subprocess


def interrupt(proc, timeout=60):
    """Ctrl-C a launch as a user would, wait for it to end (killed after `timeout` s); its output."""
    proc.send_signal(signal.SIGINT)
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()
