"""The stages of DESIGN.md's "From mesh to grid and back", one module each: the region (`select`), the cut
at its edge (`cut`), the flattening (`flatten/`), the proxy grid with its true edge and surface metric
(`grid`, `true_edge`, `surface_metric`; its spacing in `spacing`), the solve (`solve`) and the transfer
back (`writeback`); `run` runs them (`build_region`, `static_path`). Their helpers: region shapes
(`shapes`), pieces that follow the solved surface (`follow`, `closest`), a moving force's wake and padded
flattening (`wake`, `padded`).
"""
