"""The errors proxygrid raises for bad input: ValueError subclasses that name what is wrong."""


class ProxygridError(ValueError):
    """Bad input to proxygrid: the message names the file, field or option and the problem."""


class MeshError(ProxygridError):
    """A mesh that cannot be read, written or used: the message names the file and the problem."""


class SceneError(ProxygridError):
    """A scene (or scene file) that cannot be used: the message names the field and the problem."""
