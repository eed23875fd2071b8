"""Write tests/golden/digests.json from the present code (run only to set a new reference)."""

import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
from scenes import SCENES, digest_file  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main() -> None:
    out = {}
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    with tempfile.TemporaryDirectory() as tmp:
        for name, cfg, sets in SCENES:
            path = os.path.join(tmp, name + ".h5")
            cmd = [sys.executable, "-m", "granmd", "run", os.path.join(ROOT, cfg), "-o", name + ".h5", "-q"]
            for s in sets:
                cmd += ["--set", s]
            subprocess.run(cmd, check=True, cwd=tmp)
            out[name] = digest_file(path)
            print(name, len(out[name]), "entries")
    with open(os.path.join(os.path.dirname(__file__), "digests.json"), "w") as fh:
        json.dump({"commit": commit, "scenes": out}, fh, indent=1, sort_keys=True)


if __name__ == "__main__":
    main()
