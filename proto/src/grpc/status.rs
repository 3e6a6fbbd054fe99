//! How a job's typed error travels: its class (`input`, `resource`, `internal`, the classes of
//! `plahx_core::plahx::ErrorClass`) becomes a gRPC status code on the way out of the
//! coordinator, and the code becomes the class again in the client, which maps it to an exit
//! code.

use tonic::{Code, Status};

/// The status a failed job's stream ends with: input → `INVALID_ARGUMENT`, resource →
/// `UNAVAILABLE` (another try, or another cluster, may work), cancelled → `CANCELLED`,
/// anything else → `INTERNAL`.
///
/// ```
/// use plahx_proto::grpc::{error_class, job_error_status};
/// let s = job_error_status("input", "problem.pddl:3:7: unknown object `c`");
/// assert_eq!(s.code(), tonic::Code::InvalidArgument);
/// assert_eq!(error_class(s.code()), "input");
/// assert_eq!(error_class(job_error_status("resource", "no worker").code()), "resource");
/// assert_eq!(error_class(job_error_status("internal", "bug").code()), "internal");
/// ```
pub fn job_error_status(class: &str, message: &str) -> Status {
    let code = match class {
        "input" => Code::InvalidArgument,
        "resource" => Code::Unavailable,
        "cancelled" => Code::Cancelled,
        _ => Code::Internal,
    };
    Status::new(code, message)
}

/// The error class of a status code: the inverse of [`job_error_status`], with the codes of
/// transport failures (deadline, cancelled, authentication, …) counted as resource errors.
pub fn error_class(code: Code) -> &'static str {
    match code {
        Code::InvalidArgument | Code::FailedPrecondition | Code::OutOfRange => "input",
        Code::Internal | Code::DataLoss | Code::Unknown | Code::Unimplemented => "internal",
        _ => "resource",
    }
}
