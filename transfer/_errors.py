"""The error the transfer package raises for bad input."""


class TransferError(ValueError):
    """Bad input to a transfer function, or points that fall outside where they must lie."""
