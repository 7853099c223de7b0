"""Write .dvc/offline_plots.html: the page `dvc plots show` fills, with Vega, Vega-Lite and
Vega-Embed inlined, so the plots render with no network (DVC's own page loads them from a CDN
and stays blank offline). .dvc/config names it (``plots.html_template``).

    python scripts/offline_plots_template.py      # needs npm and the npm registry; rerun to update

The versions are pinned below; the scripts are the packages' own minified builds (each
BSD-3-Clause), and the page's hash is printed so a rebuild can be compared.
"""

from __future__ import annotations

import hashlib
import subprocess
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / ".dvc" / "offline_plots.html"
PACKAGES = {  # npm package -> its browser build; the majors DVC's own page loads (vega 5, vega-lite 5, embed 6)
    "vega@5.33.1": "package/build/vega.min.js",
    "vega-lite@5.23.0": "package/build/vega-lite.min.js",
    "vega-embed@6.29.0": "package/build/vega-embed.min.js",
}
PAGE = """<!DOCTYPE html>
<html>
<head>
    {{refresh_tag}}
    <meta charset="utf-8">
    <title>DVC plots (trajsynth)</title>
    <!-- written by scripts/offline_plots_template.py: {versions} (BSD-3-Clause), inlined for offline use -->
{scripts}
    <style>
        body {{ font-family: sans-serif; }}
        table {{ border-spacing: 15px; }}
    </style>
</head>
<body>
    {{plot_divs}}
</body>
</html>
"""


def build(workdir: Path) -> str:
    scripts = []
    for package, member in PACKAGES.items():
        subprocess.run(["npm", "pack", "--silent", package], cwd=workdir, check=True, capture_output=True)
        (tgz,) = workdir.glob(package.split("@")[0] + "-*.tgz")
        with tarfile.open(tgz) as tar:
            js = tar.extractfile(member).read().decode("utf-8")
        tgz.unlink()
        if "</script" in js or "{plot_divs}" in js or "{scripts}" in js:
            raise SystemExit(f"{package}: its build holds a string this page cannot inline")
        scripts.append(f"    <script>\n{js}\n    </script>")
    return PAGE.format(versions=", ".join(PACKAGES), scripts="\n".join(scripts))


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        page = build(Path(tmp))
    tmp_out = OUT.with_suffix(".html.tmp")
    tmp_out.write_text(page, encoding="utf-8")
    tmp_out.replace(OUT)  # never a half-written page
    print(f"{OUT.relative_to(ROOT)}: {len(page):,} bytes, sha256 {hashlib.sha256(page.encode()).hexdigest()[:16]}")


if __name__ == "__main__":
    main()
