"""Gains from a design's specification: the vehicle-level plan, the axis methods
(paper, place, optimal), the search, the ``[tuning]`` table and the one resolution.
"""
