"""sctmot.models"""
