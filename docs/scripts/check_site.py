"""Check the built site as a reader first sees it: every internal link of every page leads to a
page and an anchor that exist, and headless Chromium renders the index and one demo page with
a title, a heading and a figure whose image loads. Saves a screenshot of each.

    python3 docs/scripts/check_site.py [docs/_build/html] [demos/single_particle.html]

Exit code 0 when all holds, 1 with a line per fault otherwise.
"""

import argparse
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run"]


class Page(HTMLParser):
    """The ids, links, images, title and first heading of an HTML page."""

    def __init__(self, text: str):
        super().__init__()
        self.ids, self.links, self.images, self.title, self.h1 = set(), [], [], "", ""
        self._in = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "a" and a.get("href"):
            self.links.append(a["href"])
        if tag == "img" and a.get("src"):
            self.images.append(a["src"])
        if tag in ("title", "h1"):
            self._in = tag

    def handle_endtag(self, tag):
        if tag == self._in:
            self._in = None

    def handle_data(self, data):
        if self._in == "title":
            self.title += data
        elif self._in == "h1":
            self.h1 += data


def broken_links(site: Path) -> list[str]:
    """Internal links (relative, file:) to a missing file or to a missing anchor."""
    site = site.resolve()
    pages = {p.resolve(): Page(p.read_text(errors="replace")) for p in site.rglob("*.html")}
    faults = []
    for path, page in pages.items():
        for href in page.links:
            url = urlsplit(href)
            if url.scheme or url.netloc or href.startswith("mailto:"):
                continue
            target = (path.parent / unquote(url.path)).resolve() if url.path else path
            if not target.exists():
                faults.append(f"{path.relative_to(site)}: link to a missing file {href}")
            elif url.fragment and target.suffix == ".html":
                ids = pages[target].ids if target in pages else Page(target.read_text()).ids
                if unquote(url.fragment) not in ids:
                    faults.append(f"{path.relative_to(site)}: link to a missing anchor {href}")
    return faults


def rendered(browser: str, page: Path, shot: Path) -> list[str]:
    """Render ``page`` in headless Chromium: its DOM must have a title, an h1 and an image
    that exists; the screenshot is saved to ``shot``."""
    faults = []
    with tempfile.TemporaryDirectory() as profile:
        common = [browser, *FLAGS, f"--user-data-dir={profile}", "--window-size=1280,1000"]
        url = page.resolve().as_uri()
        dom = subprocess.run([*common, f"--screenshot={shot.resolve()}", "--dump-dom", url],
                             capture_output=True, text=True, timeout=120).stdout
    got = Page(dom)
    name = page.name
    if "fdsusp" not in got.title:
        faults.append(f"{name}: rendered without the title (got {got.title!r})")
    if not got.h1.strip():
        faults.append(f"{name}: rendered without a heading")
    images = [page.parent / unquote(urlsplit(s).path) for s in got.images
              if not urlsplit(s).scheme and not s.startswith("data:")]
    if not any(p.exists() and p.stat().st_size > 0 for p in images if "_static" not in p.parts):
        faults.append(f"{name}: rendered without a figure")
    if not shot.exists() or shot.stat().st_size < 10_000:
        faults.append(f"{name}: no screenshot")
    return faults


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("site", nargs="?", default="docs/_build/html",
                    help="the built site (default docs/_build/html)")
    ap.add_argument("demo", nargs="?", default="demos/single_particle.html",
                    help="the demo page to render, relative to the site (default "
                    "demos/single_particle.html)")
    args = ap.parse_args(argv)
    site, demo = Path(args.site), args.demo
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if not (site / "index.html").exists():
        print(f"check_site: no {site}/index.html (build the site first)", file=sys.stderr)
        return 2
    if browser is None:
        print("check_site: chromium is not installed (apt-get install chromium)",
              file=sys.stderr)
        return 2
    shots = site.parent / "screenshots"
    shots.mkdir(exist_ok=True)
    faults = broken_links(site)
    for page in ("index.html", demo):
        faults += rendered(browser, site / page, shots / (Path(page).stem + ".png"))
    for fault in faults:
        print(f"check_site: {fault}", file=sys.stderr)
    if not faults:
        print(f"check_site: {len(list(site.rglob('*.html')))} pages, links whole; index and "
              f"{demo} render (screenshots in {shots})")
    return 1 if faults else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
