"""sctmot.tracking"""
