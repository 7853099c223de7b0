"""The figures of docs/generation.md ("Use the model"): `trajsynth-generate` on a test pair of the default data,
and a screenshot of its interactive view in headless Chromium (needs `dvc repro` first).

    python scripts/use_the_model_figures.py      # writes reports/use_the_model/
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

POINT_CLOUD = "data/raw/obj005/pointcloud_obj005_part1"
INSTRUCTION = "Move the switch to take out the popcorn."


def main() -> None:
    from tests.helpers.browser import chromium, open_page

    out = ROOT / "reports" / "use_the_model"
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [
            str(Path(sys.executable).parent / "trajsynth-generate"),
            f"paths.root={ROOT}",
            f"generate.point_cloud={ROOT / POINT_CLOUD}",
            f"generate.instruction='{INSTRUCTION}'",
            "generate.n_samples=5",
            f"generate.out={tmp}/generated",
        ]
        start = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=ROOT)
        print(f"trajsynth-generate took {time.perf_counter() - start:.1f} s (process start included)")
        shutil.copy2(Path(tmp) / "generated" / "trajectories.png", out / "generate.png")
        shutil.copy2(Path(tmp) / "generated" / "trajectories.json", out / "trajectories.json")
        with chromium() as driver:
            errors = open_page(driver, Path(tmp) / "generated" / "trajectories.html")
            if errors:
                raise SystemExit(f"the interactive view logged errors: {errors}")
            driver.save_screenshot(str(out / "interactive_view.png"))
    print(f"wrote {out}/generate.png, interactive_view.png, trajectories.json")


if __name__ == "__main__":
    main()
