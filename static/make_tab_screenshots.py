"""Write ``static/studio_tabs.png``: every tab of the studio's panel side by side (the house
scenario mid-run; headless Chromium through Playwright, Debian's /usr/bin/chromium), for the
README.

Usage::

    python static/make_tab_screenshots.py [--out static/studio_tabs.png]
"""

from __future__ import annotations

import argparse
import io
import sys
import time
from pathlib import Path

from PIL import Image, ImageDraw
from playwright.sync_api import sync_playwright

from studio.app import Studio  # noqa: TID251 - a studio script, not planner code

HERE = Path(__file__).resolve().parent
CHROMIUM = "/usr/bin/chromium"
LAUNCH_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-dev-shm-usage",
]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=HERE / "studio_tabs.png")
    ap.add_argument("--height", type=int, default=1000)
    args = ap.parse_args(argv)
    studio = Studio(port=0, real_time_factor=8.0)
    studio.start()
    shots: list[tuple[str, Image.Image]] = []
    try:
        studio.pause().result(10)
        for _ in range(200):  # a first run, then a second one: Replay has two runs to compare
            studio.step().result(10)
        studio.reset().result(10)
        studio.set_param("apf_local.rep_gain", 6.0).result(10)
        for _ in range(120):
            studio.step().result(10)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=LAUNCH_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": args.height})
            page.set_default_timeout(120_000)
            page.goto(studio.url)
            page.wait_for_function(
                "() => !document.body.innerText.includes('Connecting...')", timeout=120_000
            )
            page.wait_for_function("() => !!(window.__hp && window.__hp.ready)", timeout=120_000)
            page.wait_for_function("() => !document.getElementById('hp-poster')", timeout=120_000)
            time.sleep(2.0)
            page.evaluate(
                "() => document.querySelectorAll('.mantine-Notification-closeButton')"
                ".forEach((b) => b.click())"
            )
            tabs = page.get_by_role("tab")
            names = [tabs.nth(i).inner_text().strip() for i in range(tabs.count())]
            for i, name in enumerate(names):
                tabs.nth(i).click()
                time.sleep(1.5)
                box = tabs.nth(0).bounding_box()
                assert box is not None
                x0 = max(0, int(box["x"]) - 12)
                png = page.screenshot(
                    clip={"x": x0, "y": 0, "width": 1280 - x0, "height": args.height}
                )
                shots.append((name or f"tab {i + 1}", Image.open(io.BytesIO(png)).convert("RGB")))
            browser.close()
    finally:
        studio.stop()
    w = sum(im.width for _, im in shots)
    h = max(im.height for _, im in shots)
    out = Image.new("RGB", (w, h + 28), (255, 255, 255))
    d = ImageDraw.Draw(out)
    x = 0
    for name, im in shots:
        out.paste(im, (x, 28))
        d.text((x + 10, 8), name, fill=(20, 20, 20))
        x += im.width
    if out.width > 3200:  # keep the README image light
        s = 3200 / out.width
        out = out.resize((3200, int(out.height * s)), Image.Resampling.LANCZOS)
    out.save(args.out, optimize=True)
    print(f"wrote {args.out} ({', '.join(n for n, _ in shots)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
