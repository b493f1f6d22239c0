"""The numerics import no ROS and no DDS library: with rclpy, cyclonedds, the message packages and
the ROS-bound parts of ``spline_msgs_py`` (runtime, message classes, node glue, bags) made
unimportable, every numerics module still imports and runs. The pure parts of ``spline_msgs_py``
(signal layouts, scenario files, the plant description, errors) stay importable: the numerics
use them."""
import subprocess
import sys

CODE = r"""
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('rclpy', 'cyclonedds', 'std_msgs', 'geometry_msgs', 'diagnostic_msgs'):
            raise ImportError('blocked: ' + name)
        if name.split('.')[:2] in (['spline_msgs_py', p] for p in ('runtime', 'msg', 'node', 'bag')):
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
import importlib, pkgutil
import spline_controller, spline_plant
skip = ('nodes',)
for pkg in (spline_controller, spline_plant):
    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):
        if any(part in skip for part in m.name.split('.')):
            continue
        importlib.import_module(m.name)
from spline_stack.scenario import load_scenario
from spline_stack.simulate import run_scenario
scn = load_scenario('adaptive_fg')
print(run_scenario(scn).e.shape)
"""


def test_numerics_import_without_ros_or_dds():
    r = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
