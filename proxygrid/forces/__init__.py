"""The kinds of force, one module each: the region a kind deforms (its shape), and the load it puts
on a proxy grid's nodes (a weight per node and a direction). Their names and properties are in
`proxygrid.registry`. Each module has:

- ``shape(state, scale=1.0) -> Shape``: the deformation region (scale times the radius);
- ``weight(state, node_rest) -> (M, N) float``: the share of the pressure each node gets (0 where
  none; NaN rest positions get 0);
- ``direction(state, node_normal) -> (3,) or (M, N, 3)``: the direction of the pressure.
"""
