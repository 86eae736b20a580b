"""The errors proxygrid raises for bad input (ValueError subclasses that name what is wrong), and the
warning it issues for what a deformation did but should not go unsaid (`ProxygridWarning`)."""


class ProxygridError(ValueError):
    """Bad input to proxygrid: the message names the file, field or option and the problem."""


class MeshError(ProxygridError):
    """A mesh that cannot be read, written or used: the message names the file and the problem."""


class SceneError(ProxygridError):
    """A scene (or scene file) that cannot be used: the message names the field and the problem."""


class ProxygridWarning(UserWarning):
    """Something a deformation did that the user should know: a region that catches nothing, a piece
    made to follow the surface it sits on or left unmoved, a radius that makes no sense, an
    unphysical dent. The message names the force (its index in the forces list) and the piece (its
    vertex count and where it is)."""


class FoldError(ProxygridError):
    """A patch that every map folds (flips faces, or overlaps its own border): the pipeline splits it
    where it turns over (`proxygrid.pipeline.select.split_at_folds`) before giving it up."""


class ProxygridMemoryError(ProxygridError, MemoryError):
    """A run that would need, or needed, more memory than the process may allocate: said before the
    allocation where it can be estimated (the message names the option, its value, the estimate and
    what is available), and what a MemoryError that still happens becomes."""
