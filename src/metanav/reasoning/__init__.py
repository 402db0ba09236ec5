"""metanav.reasoning"""
