"""Collision, skins, sight lines and contact geometry."""
