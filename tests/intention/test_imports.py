import subprocess
import sys


def test_intention_package_and_numpy_modules_do_not_import_torch():
    code = (
        "import sys, hrcdsl.intention, hrcdsl.intention.features, hrcdsl.intention.rule, "
        "hrcdsl.intention.geometric, hrcdsl.intention.dataset, hrcdsl.commands.dataset, "
        "hrcdsl.commands.train;"
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
