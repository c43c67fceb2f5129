"""The paper's blocks (Fig. 3) as Drake LeafSystems."""
