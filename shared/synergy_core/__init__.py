"""synergy_core: the science of Kutsuzawa & Hayashibe (2022), importable alone."""
