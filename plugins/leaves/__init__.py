"""Behaviour-tree leaves offered to XML trees."""
