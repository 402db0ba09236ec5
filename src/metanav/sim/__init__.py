"""metanav.sim"""
