//! The iceoryx2 node, services and ports of one server instance, with every limit set in code
//! (the defaults reserve gigabytes). Fields drop in declaration order: ports, services, node.

use super::hello::HELLO_MAX_BYTES;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::server::Server;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, request_response};
use protocol::messages::*;

type BoxError = Box<dyn std::error::Error>;

/// How many reply buffers a client may hold at once (copy=False views kept alive), plus the one in flight.
pub const MAX_BORROWED_REPLIES: usize = 4;

/// The state service's first reply segment (bytes); it grows (powers of two) for larger batches.
pub const STATE_INITIAL_BYTES: usize = 1 << 16;

/// The service factories behind the ports, kept alive as long as the ports: step, hello, state,
/// and the two event services.
type Services = (
    request_response::PortFactory<
        ipc::Service,
        [EnvCommandSlot],
        RequestHeader,
        [ReplyWord],
        ResponseHeader,
    >,
    request_response::PortFactory<ipc::Service, [u8], (), [u8], ()>,
    request_response::PortFactory<ipc::Service, [u8], StateRequestHeader, [u8], ResponseHeader>,
    event::PortFactory<ipc::Service>,
    event::PortFactory<ipc::Service>,
);

pub struct Ports {
    pub step: Server<ipc::Service, [EnvCommandSlot], RequestHeader, [ReplyWord], ResponseHeader>,
    pub hello: Server<ipc::Service, [u8], (), [u8], ()>,
    pub state: Server<ipc::Service, [u8], StateRequestHeader, [u8], ResponseHeader>,
    pub listener: Listener<ipc::Service>,
    pub notifier: Notifier<ipc::Service>,
    _services: Services,
    pub node: Node<ipc::Service>,
}

fn service_name(s: &str) -> Result<ServiceName, BoxError> {
    ServiceName::new(s).map_err(|e| format!("bad service name `{s}`: {e:?}").into())
}

impl Ports {
    /// Creates the node in `config`'s namespace, then the services of `names`.
    pub fn open(
        config: &Config,
        names: &ServiceNames,
        instance: &str,
        reply_words: usize,
    ) -> Result<Self, BoxError> {
        let node_name =
            NodeName::new(&names.server_node).map_err(|e| format!("bad node name: {e:?}"))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(config)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|e| {
                format!(
                    "cannot create the iceoryx2 node under {}: {e:?}",
                    config.global.root_path()
                )
            })?;
        // Makes a pending SIGTERM visible at once (without it SIGTERM kills the server uncleaned),
        // and removes what crashed runs of this user left behind.
        node.wait(std::time::Duration::ZERO)
            .map_err(|_| "terminated while starting")?;
        node.try_cleanup_dead_nodes();

        let hello_service = node
            .service_builder(&service_name(&names.hello)?)
            .request_response::<[u8], [u8]>()
            .max_servers(1)
            .max_clients(4)
            .max_nodes(8)
            .max_active_requests_per_client(1)
            .max_loaned_requests(1)
            .max_response_buffer_size(1)
            .max_borrowed_responses_per_pending_response(1)
            .open_or_create()?;
        let hello = hello_service
            .server_builder()
            .initial_max_slice_len(HELLO_MAX_BYTES)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_responses_per_request(1)
            .create()
            .map_err(|e| {
                format!(
                    "cannot serve `{instance}` (is another server of that name running?): {e:?}"
                )
            })?;

        let step_service = node
            .service_builder(&service_name(&names.step)?)
            .request_response::<[EnvCommandSlot], [ReplyWord]>()
            .request_user_header::<RequestHeader>()
            .response_user_header::<ResponseHeader>()
            .max_servers(1)
            .max_clients(1)
            .max_nodes(4)
            .max_active_requests_per_client(1)
            .max_loaned_requests(1)
            .max_response_buffer_size(1)
            .max_borrowed_responses_per_pending_response(MAX_BORROWED_REPLIES)
            .open_or_create()?;
        let step = step_service
            .server_builder()
            .initial_max_slice_len(reply_words)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_responses_per_request(1)
            .create()?;

        let state_service = node
            .service_builder(&service_name(&names.state)?)
            .request_response::<[u8], [u8]>()
            .request_user_header::<StateRequestHeader>()
            .response_user_header::<ResponseHeader>()
            .max_servers(1)
            .max_clients(1)
            .max_nodes(4)
            .max_active_requests_per_client(1)
            .max_loaned_requests(1)
            .max_response_buffer_size(1)
            .max_borrowed_responses_per_pending_response(1)
            .open_or_create()?;
        let state = state_service
            .server_builder()
            .initial_max_slice_len(STATE_INITIAL_BYTES)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_loaned_responses_per_request(1)
            .create()?;

        let event = |name: &str| -> Result<_, BoxError> {
            Ok(node
                .service_builder(&service_name(name)?)
                .event()
                .max_notifiers(4)
                .max_listeners(2)
                .max_nodes(8)
                .event_id_max_value(EVENT_ID_MAX)
                .notifier_dead_event(EventId::new(EVENT_NOTIFIER_DEAD))
                .notifier_dropped_event(EventId::new(EVENT_NOTIFIER_DROPPED))
                .open_or_create()?)
        };
        let to_server = event(&names.to_server)?;
        let to_client = event(&names.to_client)?;
        let listener = to_server.listener_builder().create()?;
        let notifier = to_client.notifier_builder().create()?;
        Ok(Self {
            step,
            hello,
            state,
            listener,
            notifier,
            _services: (
                step_service,
                hello_service,
                state_service,
                to_server,
                to_client,
            ),
            node,
        })
    }

    /// Wakes the client.
    pub fn notify(&self, id: usize) -> Result<(), BoxError> {
        self.notifier
            .notify_with_custom_event_id(EventId::new(id))?;
        Ok(())
    }
}
