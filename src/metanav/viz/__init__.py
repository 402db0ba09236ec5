"""metanav.viz"""
