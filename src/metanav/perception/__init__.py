"""metanav.perception"""
