"""metanav.benchmarks"""
