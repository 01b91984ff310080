"""interfaces/astro"""
