"""A sphinx-gallery scraper for Meshcat recordings: an example that writes an ``.html`` file
into its working directory gets it embedded in its page.

The file is moved to ``docs/_extra/recordings/`` (``html_extra_path`` copies it to
``recordings/`` of the built site) and shown in an iframe below the code block that wrote it,
with a link to open it on its own.
"""

from __future__ import annotations

import pathlib
import shutil


def scrape(block, block_vars, gallery_conf) -> str:
    """Move the HTML files the block wrote and return the reST that embeds them."""
    src_dir = pathlib.Path(gallery_conf["src_dir"])
    example_dir = pathlib.Path(block_vars["src_file"]).parent
    out_dir = src_dir / "_extra" / "recordings"
    rst = []
    for path in sorted(example_dir.glob("*.html")):
        out_dir.mkdir(parents=True, exist_ok=True)
        shutil.move(path, out_dir / path.name)
        url = f"../recordings/{path.name}"
        rst += [
            ".. raw:: html",
            "",
            f'   <iframe src="{url}" class="meshcat-recording" loading="lazy"'
            f' title="Meshcat recording: {path.name}"></iframe>',
            "",
            f"`Open the recording on its own page <{url}>`__ (drag to turn the view;"
            " the animation controls are in the panel on the right).",
            "",
        ]
    return "\n".join(rst)
