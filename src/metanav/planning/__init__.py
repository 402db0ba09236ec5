"""metanav.planning"""
