"""Motor catalog: datasheet data with units and sources, loaded into SI."""
