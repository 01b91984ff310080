"""sim/sensors"""
