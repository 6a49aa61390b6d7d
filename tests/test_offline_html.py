"""Nothing the course draws needs the internet: the HTML of the 2-D animations and of the 3-D
meshcat pages fetches nothing from elsewhere (an offline lab showed matplotlib's buttons blank
grey: their font-awesome icons came from a CDN)."""

import html
import re

import mujoco
import numpy as np
from matplotlib import animation

from course_lib.viz import meshcat_scene as ms
from course_lib.viz.animation import animate

# What a browser would fetch from another host: an attribute holding a URL (link href, script
# src, img src, ...), a CSS @import or url() (data: URLs are inline), a //cdn reference, and any
# absolute http(s) URL at all, except XML namespace names (identifiers, never fetched).
FETCHES = [
    re.compile(r"""\b(?:href|src|srcset|poster|data)\s*=\s*["']?\s*(?:[a-z][a-z0-9+.-]*:)?//[^"'\s>]*""", re.I),
    re.compile(r"@import[^;]*", re.I),
    re.compile(r"""(?<![\w.])url\(\s*["']?(?!data:|#)[^)"'\s]+"""),
    re.compile(r"//cdn[^\s\"'<>)]*", re.I),
    re.compile(r"""https?://(?!www\.w3\.org/(?:1999/xhtml|2000/svg|1999/xlink)\b)[^\s"'<>)]+""", re.I),
]


def external_resources(page: str) -> list[str]:
    return sorted({m.group(0) for pattern in FETCHES for m in pattern.finditer(page)})


def test_the_check_finds_what_a_browser_would_fetch():
    found = external_resources(
        '<link rel="stylesheet" href="https://maxcdn.example.com/fa.css"><script src=//cdn.example.com/x.js>'
        "</script><style>@import 'x.css'; b {background: url(img/x.png)} i {background: url(data:image/png;"
        'base64,AAAA)}</style><svg xmlns="http://www.w3.org/2000/svg"></svg> createObjectURL(blob)'
    )
    assert found == [
        "//cdn.example.com/x.js",
        "@import 'x.css'",
        'href="https://maxcdn.example.com/fa.css',
        "https://maxcdn.example.com/fa.css",
        "src=//cdn.example.com/x.js",
        "url(img/x.png",
    ]


def frames() -> list:
    return [np.full((20, 30, 3), v, dtype=np.uint8) for v in (0, 128, 255)]


def test_matplotlibs_own_animation_page_needs_a_cdn():
    # what the course's animate() replaces: if matplotlib drops the CDN link, this may go
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    image = ax.imshow(frames()[0])
    anim = animation.FuncAnimation(fig, lambda i: [image], frames=3)
    plt.close(fig)
    assert any("font-awesome" in url for url in external_resources(anim.to_jshtml()))


def test_the_course_animation_page_works_offline():
    page = animate(frames()).to_jshtml()
    assert external_resources(page) == []
    assert 'class="fa' not in page  # no icon left waiting for the icon font
    buttons = re.findall(r"<button[^>]*>\s*(.*?)</button>", page, re.S)
    assert len(buttons) == 9 and all(b.startswith("<svg") and "<path" in b for b in buttons)
    assert "anim_img" in page and "data:image/png;base64," in page  # still the frames, inline


MODEL = """
<mujoco>
  <worldbody>
    <geom type="plane" size="1 1 0.1"/>
    <body pos="0 0 0.3"><joint type="hinge"/><geom type="capsule" size="0.05 0.1"/></body>
  </worldbody>
</mujoco>
"""


def test_the_meshcat_page_works_offline():
    model = mujoco.MjModel.from_xml_string(MODEL)
    scene = ms.MeshcatScene(model)
    scene.animate(np.linspace(0, 1, 5)[:, None], fps=10)
    page = scene.html()
    assert "MeshCat.Viewer" in page and len(page) > 100_000  # the viewer bundle is inline
    assert external_resources(page) == []
    shown = scene.show().data  # what a chapter displays: the page inside an iframe's srcdoc
    assert external_resources(shown) == []
    assert external_resources(html.unescape(shown)) == []
