"""Controllers: one interface (:mod:`.base`), one module per controller, a registry."""
