"""The cell's security: identities and certificates, access-control rules, secure sessions."""
