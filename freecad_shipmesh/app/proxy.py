"""What the project's Python proxies (document objects' and view providers') share.

Their state lives in the objects' properties, so a proxy pickles nothing; FreeCAD 1.x asks a
proxy for dumps/loads, 0.20 for __getstate__/__setstate__. No FreeCAD import: the GUI's view
providers use it as the App layer's objects do.
"""


class Stateless:
    """A proxy with nothing to keep in the document file."""

    def dumps(self):
        return None

    def loads(self, state):
        return None

    def __getstate__(self):
        return None

    def __setstate__(self, state):
        return None
