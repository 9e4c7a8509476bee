"""py_trees leaf behaviours and tree factories (Explore, Reach, Grasp) — agent side only."""
