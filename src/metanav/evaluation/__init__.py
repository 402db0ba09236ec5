"""metanav.evaluation"""
