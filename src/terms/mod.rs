//! Energy terms.
