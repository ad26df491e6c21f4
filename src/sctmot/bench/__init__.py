"""sctmot.bench"""
