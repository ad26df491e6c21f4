"""sctmot.export"""
