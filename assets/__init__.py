"""The arm's MJCF and the shipped policies, installed as package data (``synergy_assets``)
so an installed ``synergy_core`` finds them without a source tree."""
