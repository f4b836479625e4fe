"""Search: routes, corridors and their refinement (algorithms on plain data)."""
