"""The HTML report in a real browser: Debian's chromium, headless.

Usage: python3 .ci/browser_check.py OUT [CHROMIUM]

OUT is the output folder of `ladcp heading` (`target/reprocess/EXAMPLE`).
Every page of OUT/report (the index and each cast page) is opened from a
copy of OUT, with a small script added that waits for the load event and
writes what the browser made of the page into the DOM: each image's
natural size, the page's rendered text (innerText) and every resource the
page fetched. Chromium dumps that DOM (--dump-dom), and this checks:

- every cast of summary.csv is on the index page, and has its own page;
- every warning of every cast log (its `# warnings (n)` section) is on the
  index page and on the cast's page;
- every <img> of every page has loaded (naturalWidth > 0), each cast page
  shows its `<cast>_summary.png` and the index the cruise section;
- nothing was fetched from anywhere but the copy's own files (file://).

Exits 1 with every failure listed, 0 with a one-line count otherwise.
Only the standard library: it runs with the system python3.
"""

import csv
import html
import json
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

CHECK = """<script>
window.addEventListener('load', function () {
  var r = {
    href: location.href,
    text: document.body.innerText,
    imgs: Array.from(document.images).map(function (i) {
      return [i.getAttribute('src'), i.naturalWidth, i.naturalHeight];
    }),
    resources: performance.getEntriesByType('resource').map(function (e) { return e.name; })
  };
  var pre = document.createElement('pre');
  pre.id = 'ci-check';
  pre.textContent = JSON.stringify(r);
  document.body.appendChild(pre);
});
</script>
"""


def flags(profile: Path) -> list[str]:
    return [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        # Any name lookup fails: a page that needs the net shows it.
        "--host-resolver-rules=MAP * ~NOTFOUND",
        # Wait (in virtual time) for the load event and its handler.
        "--virtual-time-budget=15000",
        "--dump-dom",
    ]


def render(chromium: str, page: Path, profile: Path) -> dict:
    """What the browser made of `page` (the script's JSON)."""
    text = page.read_text(encoding="utf-8")
    if "</body>" not in text:
        raise SystemExit(f"{page}: no </body>")
    page.write_text(text.replace("</body>", CHECK + "</body>", 1), encoding="utf-8")
    out = subprocess.run(
        [chromium, *flags(profile), page.as_uri()],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    m = re.search(r'<pre id="ci-check">(.*?)</pre>', out.stdout, re.S)
    if out.returncode != 0 or not m:
        raise SystemExit(
            f"{page}: chromium exit {out.returncode}, no check output\n{out.stderr[-2000:]}"
        )
    return json.loads(html.unescape(m.group(1)))


def log_warnings(log: Path) -> list[str]:
    """The `- ` lines of a cast log's `# warnings (n)` section."""
    lines = log.read_text(encoding="utf-8").splitlines()
    out, inside = [], False
    for line in lines:
        if line.startswith("# warnings ("):
            inside = True
        elif inside and line.startswith("- "):
            out.append(line[2:])
        elif inside and line.strip() and line.strip() != "none":
            inside = False
    return out


def squash(s: str) -> str:
    return " ".join(s.split())


def main() -> int:
    out = Path(sys.argv[1])
    chromium = sys.argv[2] if len(sys.argv) > 2 else "chromium"
    with open(out / "summary.csv", newline="", encoding="utf-8") as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    casts = [r[0] for r in rows[1:]]
    warnings = {c: log_warnings(out / "logs" / f"{c}.log") for c in casts}
    failures: list[str] = []
    n_pages = n_imgs = 0
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "out"
        shutil.copytree(out, copy)
        pages = [("index", copy / "report" / "index.html")] + [
            (c, copy / "report" / "casts" / f"{c}.html") for c in casts
        ]
        for who, page in pages:
            if not page.is_file():
                failures.append(f"cast {who}: no page {page.relative_to(copy)}")
        pages = [(who, page) for who, page in pages if page.is_file()]

        def one(job: tuple[int, tuple[str, Path]]) -> dict:
            # One new, empty profile per browser: three run at once.
            i, (_, page) = job
            profile = Path(tmp) / f"profile-{i}"
            profile.mkdir()
            return render(chromium, page, profile)

        with ThreadPoolExecutor(max_workers=3) as pool:
            results = list(pool.map(one, enumerate(pages)))
        for (who, page), r in zip(pages, results):
            n_pages += 1
            text = squash(r["text"])
            here = casts if who == "index" else [who]
            for c in here:
                if not re.search(rf"(?<![\w.-]){re.escape(c)}(?![\w.-])", text):
                    failures.append(f"{who}: cast {c} not on the page")
                for w in warnings[c]:
                    if squash(w) not in text:
                        failures.append(f"{who}: warning of cast {c} not on the page: {w}")
            if not r["imgs"]:
                failures.append(f"{who}: no image")
            for src, w, h in r["imgs"]:
                n_imgs += 1
                if not (w > 0 and h > 0):
                    failures.append(f"{who}: broken image {src} ({w} x {h})")
            srcs = [s for s, _, _ in r["imgs"]]
            want = "section.png" if who == "index" else f"{who}_summary.png"
            if not any(s.endswith("/" + want) for s in srcs):
                failures.append(f"{who}: no {want} among {srcs}")
            for res in r["resources"] + [r["href"]]:
                if not res.startswith("file://"):
                    failures.append(f"{who}: fetched {res}")
    if failures:
        print("\n".join(failures))
        return 1
    n_warn = sum(len(w) for w in warnings.values())
    print(
        f"browser: {n_pages} pages, {len(casts)} casts, {n_warn} warnings on the pages, "
        f"{n_imgs} images loaded, nothing fetched from the net"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
