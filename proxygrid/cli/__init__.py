"""The ``proxygrid`` command: `main` runs a command, `parser` builds every command's options, `options`
checks option values; the commands are `commands` (run, deform, demo), `sweep` (sweep, render) and
`view`; writing frames is `job`, rendering `render`, progress, summary and JSON `report`.
"""
