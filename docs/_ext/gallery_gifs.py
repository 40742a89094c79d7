"""Show the animated GIFs that gallery examples write, next to their figures.

sphinx-gallery collects matplotlib figures by itself, but an animation saved
to a file (such as :func:`skgru.mocap.save_gif` writes) is invisible to it.
This scraper looks, after each code block, for variables of the example that
are :class:`pathlib.Path` objects naming an existing ``.gif`` file it has not
shown yet, copies each file among the gallery's images and embeds it.
"""

import shutil
from pathlib import Path

from sphinx_gallery.scrapers import figure_rst


def scrape_gifs(block, block_vars, gallery_conf):
    """Embed the GIF files that the code block just wrote.

    Parameters
    ----------
    block : tuple
        The code block that ran (unused).
    block_vars : dict
        sphinx-gallery's variables of the example, with its globals and the
        iterator of image paths.
    gallery_conf : dict
        sphinx-gallery's configuration.

    Returns
    -------
    rst : str
        The reST that shows the new GIFs, or an empty string.
    """
    shown = block_vars.setdefault("skgru_gifs_shown", set())
    images = []
    for value in list(block_vars["example_globals"].values()):
        if not (isinstance(value, Path) and value.suffix.lower() == ".gif" and value.is_file()):
            continue
        # A rewritten file is new again: key on its modification time too.
        key = (str(value.resolve()), value.stat().st_mtime_ns)
        if key in shown:
            continue
        shown.add(key)
        target = Path(next(block_vars["image_path_iterator"])).with_suffix(".gif")
        shutil.copyfile(value, target)
        images.append(target)
    if not images:
        return ""
    return figure_rst(images, gallery_conf["src_dir"])
