"""metanav.mapping"""
