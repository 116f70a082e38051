"""``import cueing`` is light: the sensor models (python-control, SciPy's signal, matplotlib) are
imported when first used (PEP 562), and everything it named before is still there."""

import subprocess
import sys

import cueing


def test_import_cueing_leaves_the_sensor_models_unimported():
    # They took 2 s of every command's start-up, and a Ctrl-C in them was a traceback.
    code = ("import sys, cueing, cueing.cli; "
            "print(sorted(m for m in ('control', 'scipy.signal', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_the_names_and_submodules_it_gave_are_still_there():
    from cueing.motion import HeadMotion
    from cueing.perception import Pilot

    assert cueing.HeadMotion is HeadMotion and cueing.Pilot is Pilot
    assert set(cueing.__all__) <= set(dir(cueing))
    assert cueing.motion.STANDARD_GRAVITY == 9.80665 and cueing.perception.Pilot is Pilot
    namespace = {}
    exec("from cueing import *", namespace)
    assert namespace["Pilot"] is Pilot and namespace["STANDARD_GRAVITY"] == 9.80665
    try:
        cueing.no_such_name
    except AttributeError as error:
        assert "no attribute 'no_such_name'" in str(error)
    else:
        raise AssertionError("cueing.no_such_name did not raise")
