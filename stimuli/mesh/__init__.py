"""The mesh renderer: a head mesh built by code, its rig, shading, rasterizer and views."""
