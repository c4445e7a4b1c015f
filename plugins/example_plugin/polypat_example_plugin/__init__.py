"""polypat-example-plugin: a third-party polypat plugin in a dozen lines.

polypat finds this module through the ``polypat`` entry-point group declared in
this distribution's ``pyproject.toml`` and calls its ``@hookimpl`` functions
once, when the plugin registry is built. Each returns a list of descriptors.
"""

from polypat import PatternDescriptor, hookimpl

from .centroid import CentroidSubdivision

__version__ = "0.1.0"


@hookimpl
def polypat_register_patterns():
    return [
        PatternDescriptor(
            name="example-centroid-subdivision",
            description="(example plugin) split each k-gon into k triangles at its centroid (kis)",
            factory=CentroidSubdivision,
            produces={"tri": "3.12.12*", "quad": "4.8.8*", "hex": "3.3.3.3.3.3"},
        )
    ]
